"""``withme demo``: the main job on built-in inputs.

1. Generates an HRI 2016-style session (:mod:`withme.synthetic.session`), analyses it as
   ``withme analyze --preset hri2016`` would, writes the report, and checks every measure
   against the value known by construction (a non-zero exit if one differs).
2. Runs the real-time tracker (head pose, persons, attention cones, online with-me-ness
   per person) on a generated two-person video (:func:`withme.synthetic.session.two_person_video`:
   the photos of Eileen Collins (scikit-image) and Grace Hopper (matplotlib) on 3D heads
   that look at the robot, at each other and away at known times; one leaves for 2 s),
   writes its logs and an annotated video, and checks each person's focus (at least 95% of
   frames as the true head poses give it), their ids, and their final W against the truth.
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "demo",
        help="run the analysis on a generated session whose answer is known",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    from withme.pose import methods

    p.add_argument("--out", type=Path, default=Path("demo-out"), metavar="DIR",
                   help="output folder")
    p.add_argument("--no-track", action="store_true", help="skip the tracker part")
    p.add_argument("--method", choices=methods(), default=None,
                   help="head-pose method of the tracker part (default: the first that can "
                   "run here, mesh where it can)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar (by default a bar only on a terminal)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.cli.analyze import format_table
    from withme.data.config import load_preset
    from withme.pipeline.analyze import analyze_folders
    from withme.synthetic.session import make_session

    out: Path = args.out
    session, known = make_session(out / "input")
    print(f"generated session: {session} (robot log + ELAN coding, hri2016 preset)")
    summary, written = analyze_folders([session], load_preset("hri2016"), out / "analysis",
                                       progress=False if args.quiet else None)
    print(format_table(summary))
    row = summary.rows[session.name]
    checks = [
        ("agreement_pct", known.agreement_pct),
        ("withmeness_truth_pct", known.withmeness_truth_pct),
        ("withmeness_robot_pct", known.withmeness_robot_pct),
        ("withmeness_robot_no_other_pct", known.withmeness_robot_no_other_pct),
    ]
    print("\nmeasure                          known   measured")
    ok = True
    for name, value in checks:
        good = abs(row[name] - value) < 1e-6
        ok &= good
        print(f"{name:<30} {value:7.2f}   {row[name]:7.2f}  {'ok' if good else 'DIFFERS'}")
    print("\nwrote " + ", ".join(str(p) for p in written))
    if not args.no_track:
        ok &= run_tracker_demo(out, args.method, False if args.quiet else None)
    return 0 if ok else 1


def run_tracker_demo(out: Path, method: str | None = None,
                     progress: bool | None = None) -> bool:
    """The tracker on the two-person video; per-person checks against the known answers."""
    import csv
    import math

    from withme.data.cells import read_role_cell, subject_name
    from withme.errors import BackendUnavailable
    from withme.io.scenefile import scene_from_toml
    from withme.pipeline.track import run_tracker
    from withme.pose import methods, unavailable_reason
    from withme.synthetic.session import (
        TWO_PERSON_PHASES,
        truth_focus,
        two_person_config,
        two_person_video,
    )

    preferred = method or methods()[0]
    why = unavailable_reason(preferred) if preferred == "mesh" else None
    if why is not None:  # its checks hold for the default method, not for `paper`
        raise BackendUnavailable(
            f"The demo's tracker part runs the head-pose method 'mesh', which cannot run "
            f"here: {why}. Install it with: pip install 'withme[demo]' (or run the "
            "analysis part alone: withme demo --no-track)"
        )
    track_dir = out / "track"
    video = two_person_video()
    scene = scene_from_toml(video.scene_toml, "the two-person scene")
    config = two_person_config()
    print(f"\ntracking the generated two-person video ({video.n} frames, {video.fps:.0f} fps)")
    summary = run_tracker(video.frames(), scene, config, track_dir, camera=video.camera,
                          phases=list(TWO_PERSON_PHASES), annotate=track_dir / "annotated.mp4",
                          method=method, progress=progress)
    truth = truth_focus(video, scene, config, TWO_PERSON_PHASES)
    with (track_dir / "focus.csv").open(encoding="utf-8") as f:
        got = {(float(r["t"]), subject_name(r["person"], read_role_cell(r["role"]))):
               r["targets"] for r in csv.DictReader(f)}  # the persons by role, as the truth
    print(f"{summary.frames} frames, {summary.fps:.0f} frames/s, persons: "
          f"{', '.join(sorted({name for _, name in got}))}")
    print("\nperson        focus agrees   final W (truth)   final W (measured)")
    ok = {name for _, name in got} == {"Child", "Facilitator"}
    for name in ("Child", "Facilitator"):
        keys = [k for k in truth if k[1] == name]
        agree = sum(got.get(k) == truth[k][0] for k in keys) / len(keys)
        w_true = truth[keys[-1]][1]
        w_got = summary.last_w.get(name, math.nan)
        good = agree >= 0.95 and abs(w_got - w_true) <= 0.05
        ok &= good
        print(f"{name:<13} {100 * agree:10.1f} %   {w_true:15.3f}   {w_got:18.3f}  "
              f"{'ok' if good else 'DIFFERS'}")
    files = [*summary.files, *([summary.annotated] if summary.annotated else [])]
    print("wrote " + ", ".join(str(p) for p in files))
    return ok
