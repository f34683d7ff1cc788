"""Person 1 of the vfoa_idiap recording: every attention model against the manual coding.

Usage: python benchmarks/focus_models.py [VFOA_DIR] [--halves]
(default: ../shared/data/vfoa_idiap)

Runs each attention model of :mod:`withme.attention.models` over the recording's head poses
(the robot a sphere of 0.12 m at the camera, each other person's head a sphere of 0.10 m
at their sellion, as in the recording's README), writes each focus table
(``t,person,targets,probabilities``) to a temporary folder, and evaluates it with
``withme evaluate-focus`` against person 1's coding (``examples/vfoa_idiap.toml`` maps
the labels). Prints one row per model: frames, agreement, Cohen's kappa. Person 2's coding
is not there (an unseen check), so only person 1 is evaluated. With ``--halves``, each model
also runs on each half of the recording alone (a fresh model on each, as on a session it
never saw), scored on that half.
"""

from __future__ import annotations

import csv
import sys
import tempfile
from pathlib import Path

import numpy as np

from withme.attention.models import AttentionSettings, PersonAttention
from withme.attention.probabilistic import forward_backward
from withme.geometry.scene import SceneView, Sphere
from withme.geometry.transforms import Transform, rotation_from_aflw_angles
from withme.io.configfile import read_config
from withme.io.focustable import format_probabilities
from withme.pipeline.evaluate_focus import evaluate

ROOT = Path(__file__).resolve().parent.parent
ROBOT_RADIUS, HEAD_RADIUS = 0.12, 0.10

VARIANTS: list[tuple[str, AttentionSettings, bool]] = [
    ("paper cone (40 deg)", AttentionSettings("paper"), False),
    ("eye-head gain (pan 0.69), cone", AttentionSettings("eyehead"), False),
    ("eye-head gain (Idiap 0.6/0.4), cone",
     AttentionSettings("eyehead", head_share=(0.6, 0.4)), False),
    ("+ Gaussian tolerance, per frame (no HMM)",
     AttentionSettings("probabilistic", dwell=1e-9), False),
    ("+ HMM forward filter (online: probabilistic)", AttentionSettings("probabilistic"), False),
    ("+ forward-backward (offline)", AttentionSettings("probabilistic"), True),
    ("+ target offsets learnt online (adaptive, default)", AttentionSettings("adaptive"),
     False),
]


def read_poses(path: Path) -> dict[int, tuple[float, dict[int, Transform]]]:
    """frame -> (t, person id -> T_camera_face)."""
    out: dict[int, tuple[float, dict[int, Transform]]] = {}
    with path.open(newline="", encoding="utf-8") as f:
        for r in csv.DictReader(f):
            rot = rotation_from_aflw_angles(float(r["yaw"]), float(r["pitch"]), float(r["roll"]))
            pos = np.array([float(r["x"]), float(r["y"]), float(r["z"])])
            frame = int(r["frame"])
            out.setdefault(frame, (float(r["t"]), {}))[1][int(r["face"])] = Transform(rot, pos)
    return out


def focus_table(poses: dict[int, tuple[float, dict[int, Transform]]],
                settings: AttentionSettings, smooth: bool, out: Path) -> Path:
    people = sorted({p for _, heads in poses.values() for p in heads})
    models = {p: PersonAttention(settings) for p in people}
    rows: dict[int, list[tuple[float, str, tuple[str, ...] | None, dict[str, float] | None]]]
    rows = {p: [] for p in people}
    for frame in sorted(poses):
        t, heads = poses[frame]
        for p in people:
            others = [q for q in people if q != p and q in heads]
            names = ("Robot", *(f"person_{q}" for q in others))
            pos = np.array([np.zeros(3), *(heads[q].translation for q in others)])
            view = SceneView(t, names, names, pos, np.repeat(np.eye(3)[None], len(names), 0),
                             (Sphere(ROBOT_RADIUS), *[Sphere(HEAD_RADIUS)] * len(others)))
            est = models[p].update(t, heads.get(p), view)
            targets = None if est.focus is None else est.focus.targets
            rows[p].append((t, f"person_{p}", targets, est.probabilities))
    if smooth:  # offline: forward-backward over each person's likelihoods (fixed targets)
        for p in people:
            rows[p] = _smoothed(rows[p], poses, p, settings)
    path = out / "focus.csv"
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("t", "person", "targets", "probabilities"))
        for p in people:
            for t, name, targets, probs in rows[p]:
                cell = "?" if targets is None else "|".join(targets)
                w.writerow((f"{t:.4f}", name, cell, format_probabilities(probs)))
    return path


def _smoothed(rows, poses, p, settings):  # type: ignore[no-untyped-def]
    """Recompute the likelihoods the filter saw and smooth them (the targets are fixed)."""
    from withme.attention.eyehead import EyeHeadModel, target_angles
    from withme.attention.probabilistic import likelihoods

    eyes = EyeHeadModel(settings.head_share, settings.reference_window, settings.up)
    times, lik, names_seen = [], [], None
    for frame in sorted(poses):
        t, heads = poses[frame]
        others = [q for q in sorted(heads) if q != p]
        names = ("Robot", *(f"person_{q}" for q in others))
        names_seen = names_seen or names
        if names != names_seen:
            raise SystemExit("forward-backward here needs the same targets in every frame")
        gaze = eyes.update(t, heads[p].rotation, heads[p].translation)
        pos = np.array([np.zeros(3), *(heads[q].translation for q in others)])
        _, miss = target_angles(gaze, pos, [ROBOT_RADIUS] + [HEAD_RADIUS] * len(others))
        tol = np.full(len(names), settings.tolerance_of("", "")) / settings.unfocused_at
        times.append(t)
        lik.append(likelihoods(miss, tol, settings.unfocused_at))
    prob = forward_backward(times, np.array(lik), settings.dwell)
    assert names_seen is not None
    out = []
    for (t, name, _, _), row in zip(rows, prob, strict=True):
        k = int(np.argmax(row))
        targets = () if k == len(names_seen) else (names_seen[k],)
        out.append((t, name, targets, dict(zip((*names_seen, "none"), row.tolist(),
                                                strict=True))))
    return out


def main() -> int:
    args = [a for a in sys.argv[1:] if a != "--halves"]
    halves = "--halves" in sys.argv[1:]
    data = Path(args[0]) if args else ROOT.parent / "shared/data/vfoa_idiap"
    if not (data / "pose.csv").is_file():
        print(f"no vfoa_idiap recording in {data}", file=sys.stderr)
        return 1
    config = read_config(ROOT / "examples" / "vfoa_idiap.toml")
    poses = read_poses(data / "pose.csv")
    print(f"person 1 of {data}: {len(poses)} frames")
    print(f"{'model':<52} {'frames':>6} {'agreement':>9} {'kappa':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for label, settings, smooth in VARIANTS:
            table = focus_table(poses, settings, smooth, Path(tmp))
            (r,) = [c for c in evaluate(table, data / "vfoa_person1.csv", config, 0.0005)
                    if c.person == "person_1"]
            print(f"{label:<52} {r.compared:>6} {r.agreement:>9.3f} {r.kappa:>6.3f}")
        if halves:
            frames = sorted(poses)
            cut = len(frames) // 2
            for part, keep in (("first half", frames[:cut]), ("second half", frames[cut:])):
                print(f"\n{part} alone ({len(keep)} frames, a fresh model):")
                sub = {f: poses[f] for f in keep}
                for label, settings, smooth in VARIANTS:
                    if smooth:
                        continue
                    table = focus_table(sub, settings, False, Path(tmp))
                    (r,) = [c for c in evaluate(table, _coding_of(data, keep, Path(tmp)),
                                                config, 0.0005) if c.person == "person_1"]
                    print(f"{label:<52} {r.compared:>6} {r.agreement:>9.3f} {r.kappa:>6.3f}")
    return 0


def _coding_of(data: Path, frames: list[int], tmp: Path) -> Path:
    """Person 1's coding of ``frames`` only."""
    keep = set(frames)
    out = tmp / "coding_part.csv"
    with (data / "vfoa_person1.csv").open(newline="", encoding="utf-8") as f, \
            out.open("w", newline="", encoding="utf-8") as g:
        rows = csv.reader(f)
        w = csv.writer(g, lineterminator="\n")
        w.writerow(next(rows))
        w.writerows(r for r in rows if int(r[0]) in keep)
    return out


if __name__ == "__main__":
    sys.exit(main())
