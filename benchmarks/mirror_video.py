"""Mirror symmetry of the head pose on video, tracked as video (keyframes and optical
flow), with and without the face mesh's mirror image: a check that needs no labels.

Usage: python benchmarks/mirror_video.py [--frames 300] [--max-faces 4] [--csv OUT]

Each shared video (``../shared/data/videos``, its first ``--frames`` frames) is tracked by
``mesh`` as a video, then its horizontal mirror (every frame ``I[:, ::-1]``) likewise, by a
camera with its principal point at the frame's centre (``(w - 1) / 2``, ``(h - 1) / 2``). On
each frame, each face is paired with the mirrored clip's face whose box centre is nearest
the mirror of its own (within a quarter of its box width); a correct estimator gives
``yaw' = -yaw``, ``roll' = -roll``, ``pitch' = pitch``. Unlike
``benchmarks/mirror_symmetry.py``, which meshes single frames, this goes through what a
video goes through: meshes on keyframes, in crops placed from the last mesh, and optical
flow in between.

Printed, per clip and over all, for ``mirror`` on (the default) and off
(``MeshEstimator(mirror=False)``, ``--no-mesh-mirror``): the pairs (pairs with an
asymmetry beyond 20 degrees, a failed fit on one side, counted apart and left out), the
mean absolute ``|yaw + yaw'|``, ``|roll + roll'|`` and ``|pitch - pitch'|`` (degrees, AFLW
convention) and the mean of ``yaw + yaw'`` with its standard error (the bias), the jitter
(mean absolute change of a face's yaw from one frame to the next, in the clip as it is;
degrees) and the CPU time per frame (``time.process_time``, one thread, decoding not
included; it depends on the machine's load).
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mirror_symmetry import GROSS_DEG, SHARED, centre  # noqa: E402


def clips(limit: int) -> list[tuple[str, list[np.ndarray], float]]:
    """(name, BGR frames, frames per second) of each shared video."""
    import cv2

    videos = SHARED / "videos"
    if not videos.is_dir():
        sys.exit(f"error: {videos} not found (the shared data folder)")
    out = []
    for path in sorted(videos.iterdir()):
        if path.suffix.lower() not in (".mp4", ".mov", ".avi"):
            continue
        cap = cv2.VideoCapture(str(path))
        fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
        frames: list[np.ndarray] = []
        while len(frames) < limit:
            ok, img = cap.read()
            if not ok:
                break
            frames.append(img)
        cap.release()
        if frames:
            out.append((path.name, frames, float(fps)))
    return out


def track(est: Any, frames: list[np.ndarray], fps: float) -> tuple[list[list[Any]], float]:
    """The poses of every frame, tracked from a reset, and the CPU ms per frame."""
    est.reset()
    poses = []
    t0 = time.process_time()
    for i, img in enumerate(frames):
        poses.append(est.estimate(img, i / fps))
    return poses, (time.process_time() - t0) * 1e3 / max(len(frames), 1)


def asymmetries(a: list[list[Any]], b: list[list[Any]], w: int) -> list[tuple[float, ...]]:
    """(yaw + yaw', roll + roll', pitch - pitch') of every face paired with its mirror's."""
    rows = []
    for pa, pb in zip(a, b, strict=True):
        for p in pa:
            cx, cy = centre(p.box)
            q = min(pb, key=lambda q: math.dist(centre(q.box), (w - 1 - cx, cy)), default=None)
            if q is None or math.dist(centre(q.box), (w - 1 - cx, cy)) > 0.25 * p.box[2]:
                continue
            (y1, p1, r1), (y2, p2, r2) = p.angles, q.angles
            rows.append((y1 + y2, r1 + r2, p1 - p2))
    return rows


def jitter(poses: list[list[Any]]) -> list[float]:
    """|yaw change| of each face from one frame to the next (degrees)."""
    out, last = [], {}
    for frame in poses:
        now = {p.face_id: p.angles[0] for p in frame}
        out += [abs(v - last[k]) for k, v in now.items() if k in last]
        last = now
    return out


def cells(rows: list[tuple[float, ...]], jit: list[float], ms: float) -> str:
    v = np.array([r for r in rows if max(map(abs, r)) <= GROSS_DEG]).reshape(-1, 3)
    n_gross = len(rows) - len(v)
    if len(v) == 0:
        return f"0 ({n_gross}) | - | - | - | - | - | {ms:.1f}"
    mean_abs = np.abs(v).mean(axis=0)
    se = v[:, 0].std(ddof=1) / math.sqrt(len(v)) if len(v) > 1 else math.nan
    jm = f"{np.mean(jit):.3f}" if jit else "-"
    return (f"{len(v)} ({n_gross}) | {mean_abs[0]:.2f} | {mean_abs[1]:.2f} | "
            f"{mean_abs[2]:.2f} | {v[:, 0].mean():+.2f} ± {se:.2f} | {jm} | {ms:.1f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=300, help="frames per clip (300)")
    parser.add_argument("--max-faces", type=int, default=4)
    parser.add_argument("--csv", type=Path, help="write one row per face pair here")
    args = parser.parse_args(argv)
    import cv2

    from withme.geometry.camera import CameraIntrinsics
    from withme.pose import create_estimator

    cv2.setNumThreads(1)
    videos = clips(args.frames)
    print(f"mesh on video: mirror asymmetry (degrees), jitter, CPU; first {args.frames} "
          "frames of each clip")
    print("| clip | mirror image | pairs (gross) | abs yaw+yaw' | abs roll+roll' | "
          "abs pitch-pitch' | yaw+yaw' (bias) | jitter | CPU ms/frame |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    every: dict[bool, tuple[list[tuple[float, ...]], list[float], list[float]]] = {
        True: ([], [], []), False: ([], [], [])}
    records = []
    for name, frames, fps in videos:
        h, w = frames[0].shape[:2]
        f = w / 2.0 / math.tan(math.radians(30.0))  # 60 degrees horizontally (the default)
        camera = CameraIntrinsics(f, f, (w - 1) / 2.0, (h - 1) / 2.0, np.zeros(5), w, h)
        mirrored = [np.ascontiguousarray(img[:, ::-1]) for img in frames]
        for mirror in (True, False):
            est: Any = create_estimator("mesh", camera, max_faces=args.max_faces,
                                        mirror=mirror)
            a, ms_a = track(est, frames, fps)
            b, ms_b = track(est, mirrored, fps)
            rows, jit = asymmetries(a, b, w), jitter(a)
            acc = every[mirror]
            acc[0].extend(rows)
            acc[1].extend(jit)
            acc[2].extend([ms_a, ms_b] * len(frames))  # the mean over all frames
            records += [(name, mirror, *r) for r in rows]
            print(f"| {name} | {'on' if mirror else 'off'} | "
                  f"{cells(rows, jit, (ms_a + ms_b) / 2)} |", flush=True)
    for mirror in (True, False):
        rows, jit, ms = every[mirror]
        print(f"| all | {'on' if mirror else 'off'} | "
              f"{cells(rows, jit, float(np.mean(ms)) if ms else math.nan)} |")
    if args.csv:
        with args.csv.open("w", newline="") as fh:
            wr = csv.writer(fh, lineterminator="\n")
            wr.writerow(["clip", "mirror", "yaw+yaw'", "roll+roll'", "pitch-pitch'"])
            for rec in records:
                wr.writerow([rec[0], int(rec[1]), *(f"{x:.4f}" for x in rec[2:])])
    return 0


if __name__ == "__main__":
    sys.exit(main())
