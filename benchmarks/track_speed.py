"""Frames per second of ``withme track``, end to end, beside head pose alone; single-threaded.

Usage: python benchmarks/track_speed.py VIDEO [--scene hri2016] [--method mesh] [--repeat 2]

Three passes over the same decoded frames (decoding is timed apart, once):

* ``pose``: head pose alone as ``withme pose`` does it (``estimator.estimate``, and the row
  of ``pose.csv`` written and flushed);
* ``track``: the same, then focus and online with-me-ness (:meth:`Tracker.step`) and the
  rows of ``focus.csv`` and ``withmeness.csv`` written and flushed, as ``withme track`` does
  without ``--annotate``; the time of focus + W + their logs is also summed apart;
* ``replay``: focus + W + their logs alone, on the head poses recorded by the track pass.

Passes are interleaved and the best of ``--repeat`` kept (other work on the machine makes
single runs noisy). The target: focus and with-me-ness add under 5% to the cost of pose.
The last line is ``pose_fps=... track_fps=... overhead_pct=... replay_overhead_pct=...``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video")
    parser.add_argument("--scene", default="hri2016")
    parser.add_argument("--method", default=None)
    parser.add_argument("--repeat", type=int, default=2, help="passes of each kind (best kept)")
    args = parser.parse_args(argv)

    import cv2

    from withme.io.posecsv import PoseCsvWriter
    from withme.io.scenefile import load_scene
    from withme.pose import DEFAULT_METHOD, create_estimator
    from withme.tracker import Tracker, TrackWriters

    cv2.setNumThreads(1)
    method = args.method or DEFAULT_METHOD
    cap = cv2.VideoCapture(args.video)
    if not cap.isOpened():
        sys.exit(f"error: {args.video}: cannot open the video")
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    frames = []
    t0 = time.perf_counter()
    while True:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    decode = time.perf_counter() - t0
    cap.release()
    n = len(frames)
    if n == 0:
        sys.exit(f"error: {args.video}: no frame decoded")
    scene = load_scene(args.scene)

    def pose_pass() -> float:
        """Pose alone, as ``withme pose`` does it: estimate, and write pose.csv."""
        est = create_estimator(method, max_faces=1)
        with tempfile.TemporaryDirectory() as tmp, PoseCsvWriter(Path(tmp) / "p.csv") as out:
            start = time.perf_counter()
            for k, img in enumerate(frames):
                out.write(args.video, k, k / fps, est.estimate(img, k / fps))
            return time.perf_counter() - start

    def track_pass() -> tuple[float, float, list[list[object]]]:
        """withme track without --annotate; also times focus + W + their logs apart."""
        est = create_estimator(method, max_faces=1)
        tracker = Tracker(scene, estimator=est)
        extra = 0.0
        recorded: list[list[object]] = []
        with tempfile.TemporaryDirectory() as tmp, TrackWriters(Path(tmp), args.video) as out:
            start = time.perf_counter()
            for k, img in enumerate(frames):
                poses = est.estimate(img, k / fps)
                out.pose.write(args.video, k, k / fps, poses)
                b = time.perf_counter()
                frame = tracker.step(poses, k / fps, k)
                out.write_focus(frame)
                extra += time.perf_counter() - b
                recorded.append(poses)
            total = time.perf_counter() - start
        return total, extra, recorded

    def replay(recorded: list[list[object]]) -> float:
        """Focus + W + their logs alone, on the recorded head poses."""
        tracker = Tracker(scene, estimator=object())
        with tempfile.TemporaryDirectory() as tmp, TrackWriters(Path(tmp), args.video) as out:
            start = time.perf_counter()
            for k, poses in enumerate(recorded):
                out.write_focus(tracker.step(poses, k / fps, k))
            return time.perf_counter() - start

    pose_runs, track_runs = [], []
    for _ in range(args.repeat):  # interleaved, best of each: other load on the machine
        pose_runs.append(pose_pass())
        track_runs.append(track_pass())
    pose_s = min(pose_runs)
    total, extra, recorded = min(track_runs, key=lambda r: r[0])
    replay_s = min(replay(recorded) for _ in range(3))
    with_face = sum(1 for p in recorded if p)
    print(f"{args.video}: {n} frames, {with_face} with a face, method {method}, scene "
          f"{args.scene}, single-threaded, best of {args.repeat}")
    print(f"  decode                 {n / decode:8.1f} fps  {1e3 * decode / n:7.3f} ms/frame")
    print(f"  pose alone (+pose.csv) {n / pose_s:8.1f} fps  {1e3 * pose_s / n:7.3f} ms/frame")
    print(f"  track, end to end      {n / total:8.1f} fps  {1e3 * total / n:7.3f} ms/frame")
    print(f"  focus + W + logs, in the track pass   {1e3 * extra / n:7.3f} ms/frame "
          f"= {100 * extra / pose_s:.2f}% of pose")
    print(f"  focus + W + logs, replayed on poses   {1e3 * replay_s / n:7.3f} ms/frame "
          f"= {100 * replay_s / pose_s:.2f}% of pose")
    print(f"pose_fps={n / pose_s:.1f} track_fps={n / total:.1f} "
          f"overhead_pct={100 * extra / pose_s:.2f} "
          f"replay_overhead_pct={100 * replay_s / pose_s:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
