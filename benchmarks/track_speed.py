"""Frames per second of ``withme track``, end to end, beside head pose alone; single-threaded.

Usage: python benchmarks/track_speed.py VIDEO [--scene hri2016] [--method mesh] [--repeat 2]
       [--people 1|4]

``--people 4`` tiles every frame 2x2 (four copies of the video, each at half size), so that
four faces are in view and four persons are followed. Three passes over the same decoded
frames (decoding is timed apart, once):

* ``pose``: head pose alone as ``withme pose`` does it (``estimator.estimate``, and the rows
  of ``pose.csv`` written and flushed);
* ``track``: the same, then persons, focus and online with-me-ness for every person
  (:meth:`withme.pipeline.online.OnlineCore.step`) and the rows of ``pose.csv`` (with the person),
  ``focus.csv`` and ``withmeness.csv`` written and flushed
  (:class:`withme.pipeline.outputs.session.SessionWriter`), as ``withme track`` does without
  ``--annotate``; the time of everything after the estimator is also summed apart;
* ``replay``: persons + focus + W + their logs alone, on the head poses recorded by the
  track pass.

The tracker's re-identification (dlib's descriptor when a track starts) and the shot-cut
detector run as in ``withme track``; the descriptors (dlib's ResNet run with numpy, about
14 ms each on one core) are timed apart: they cost once per new track, so their share
shrinks with the length of the video. Passes are interleaved and the best of ``--repeat``
kept. The target: with four people, focus, W and logs add under 10% to the cost of pose.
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

import numpy as np  # noqa: E402


def tiled(img: np.ndarray) -> np.ndarray:
    """Four half-size copies of a frame in a 2x2 grid (the frame's own size)."""
    import cv2

    h, w = img.shape[:2]
    small = cv2.resize(img, (w // 2, h // 2), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(np.vstack([np.hstack([small, small])] * 2))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video")
    parser.add_argument("--scene", default="hri2016")
    parser.add_argument("--method", default=None)
    parser.add_argument("--repeat", type=int, default=2, help="passes of each kind (best kept)")
    parser.add_argument("--people", type=int, default=1, choices=(1, 4))
    args = parser.parse_args(argv)

    import cv2

    from withme.io.posecsv import PoseCsvWriter
    from withme.io.scenefile import load_scene
    from withme.people.appearance import ShotCutDetector, default_appearance
    from withme.pipeline.online import OnlineCore
    from withme.pipeline.outputs.session import SessionWriter
    from withme.pose import DEFAULT_METHOD, create_estimator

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
        frames.append(tiled(img) if args.people == 4 else img)
    decode = time.perf_counter() - t0
    cap.release()
    n = len(frames)
    if n == 0:
        sys.exit(f"error: {args.video}: no frame decoded")
    scene = load_scene(args.scene)
    people = args.people

    class TimedAppearance:
        """dlib's descriptor, timed: its face chip (``sample``, once per new track) and the
        network (``describe``, only when a comparison needs it), apart."""

        def __init__(self) -> None:
            self.model = default_appearance()
            self.threshold = self.model.threshold if self.model is not None else 0.6
            self.calls = 0
            self.seconds = 0.0  # chips and networks
            self.network_seconds = 0.0

        def sample(self, image: object, pose: object) -> object:
            start = time.perf_counter()
            assert self.model is not None
            out = self.model.sample(image, pose)
            self.seconds += time.perf_counter() - start
            return out

        def describe(self, sample: object) -> object:
            start = time.perf_counter()
            assert self.model is not None
            out = self.model.describe(sample)  # type: ignore[arg-type]
            self.seconds += time.perf_counter() - start
            self.network_seconds += time.perf_counter() - start
            self.calls += 1
            return out

    timers: list[TimedAppearance] = []

    def core() -> OnlineCore:
        timed = TimedAppearance()
        timers.append(timed)
        return OnlineCore(scene, max_people=people,
                          appearance=timed if timed.model is not None else None,
                          cuts=ShotCutDetector())

    def pose_pass() -> float:
        """Pose alone, as ``withme pose`` does it: estimate, and write pose.csv."""
        est = create_estimator(method, max_faces=people)
        with tempfile.TemporaryDirectory() as tmp, PoseCsvWriter(Path(tmp) / "p.csv") as out:
            start = time.perf_counter()
            for k, img in enumerate(frames):
                out.write(args.video, k, k / fps, est.estimate(img, k / fps))
            return time.perf_counter() - start

    def track_pass() -> tuple[float, float, list[list[object]], int]:
        """withme track without --annotate; also times persons + focus + W + logs apart."""
        est = create_estimator(method, max_faces=people)
        online = core()
        extra = 0.0
        recorded: list[list[object]] = []
        rows = 0
        with tempfile.TemporaryDirectory() as tmp, SessionWriter(Path(tmp), args.video) as out:
            start = time.perf_counter()
            for k, img in enumerate(frames):
                poses = est.estimate(img, k / fps)
                b = time.perf_counter()
                frame = online.step(poses, k / fps, k, image=img)
                out.write(frame)
                extra += time.perf_counter() - b
                rows += len(frame.persons)
                recorded.append(poses)
            total = time.perf_counter() - start
        return total, extra, recorded, rows

    def replay(recorded: list[list[object]], identity: bool = True) -> float:
        """Persons + focus + W + their logs alone, on the recorded head poses; without
        ``identity``, no face descriptor and no shot-cut detector (ids by position only):
        what focus, W and the logs cost."""
        online = core() if identity else OnlineCore(scene, max_people=people)
        with tempfile.TemporaryDirectory() as tmp, SessionWriter(Path(tmp), args.video) as out:
            start = time.perf_counter()
            for k, poses in enumerate(recorded):
                out.write(online.step(poses, k / fps, k, image=frames[k]))
            return time.perf_counter() - start

    pose_runs: list[float] = []
    track_runs: list[tuple[float, float, list[list[object]], int]] = []
    for _ in range(args.repeat):  # interleaved, best of each: other load on the machine
        pose_runs.append(pose_pass())
        track_runs.append(track_pass())
    pose_s = min(pose_runs)
    best = min(range(len(track_runs)), key=lambda k: track_runs[k][0])
    total, extra, recorded, rows = track_runs[best]
    described = timers[best]
    replays = []
    for _ in range(3):
        replays.append((replay(recorded), timers[-1].seconds))
    replay_s, replay_desc = min(replays)
    bare_s = min(replay(recorded, identity=False) for _ in range(3))
    faces = sum(len(p) for p in recorded)
    print(f"{args.video}: {n} frames{' tiled 2x2' if people == 4 else ''}, {faces} faces, "
          f"{rows} focus rows, method {method}, scene {args.scene}, --max-people {people}, "
          f"single-threaded, best of {args.repeat}")
    print(f"  decode                 {n / decode:8.1f} fps  {1e3 * decode / n:7.3f} ms/frame")
    print(f"  pose alone (+pose.csv) {n / pose_s:8.1f} fps  {1e3 * pose_s / n:7.3f} ms/frame")
    print(f"  track, end to end      {n / total:8.1f} fps  {1e3 * total / n:7.3f} ms/frame")
    print(f"  persons + focus + W + logs, in the track pass   {1e3 * extra / n:7.3f} ms/frame "
          f"= {100 * extra / pose_s:.2f}% of pose")
    print(f"  persons + focus + W + logs, replayed on poses   {1e3 * replay_s / n:7.3f} "
          f"ms/frame = {100 * replay_s / pose_s:.2f}% of pose")
    steady = extra - described.seconds
    each = (f", {1e3 * described.network_seconds / described.calls:.0f} ms each"
            if described.calls else "")
    print(f"    of which face descriptors: {described.calls} networks run (when a new track "
          f"is compared){each}; with the chips cut at each new track, "
          f"{1e3 * described.seconds / n:.3f} ms/frame over this clip")
    print(f"  the rest (persons, cuts, focus, W, the three logs)  {1e3 * steady / n:7.3f} "
          f"ms/frame = {100 * steady / pose_s:.2f}% of pose")
    replay_steady = replay_s - replay_desc
    print(f"  replayed, without the descriptors ({1e3 * replay_desc / n:.3f} ms/frame)     "
          f"{1e3 * replay_steady / n:7.3f} ms/frame = {100 * replay_steady / pose_s:.2f}% of "
          "pose")
    print(f"  focus + W + logs (ids by position, no cut detector), replayed  "
          f"{1e3 * bare_s / n:7.3f} ms/frame = {100 * bare_s / pose_s:.2f}% of pose")
    print(f"pose_fps={n / pose_s:.1f} track_fps={n / total:.1f} "
          f"overhead_pct={100 * extra / pose_s:.2f} "
          f"overhead_without_descriptors_pct={100 * steady / pose_s:.2f} "
          f"replay_overhead_pct={100 * replay_s / pose_s:.2f} "
          f"replay_without_descriptors_pct={100 * replay_steady / pose_s:.2f} "
          f"focus_w_logs_pct={100 * bare_s / pose_s:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
