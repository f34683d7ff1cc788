"""Where the slow frames of ``withme ros`` go: the node's core, offline, frame by frame.

Usage:
    python benchmarks/core_frame_times.py [VIDEO] [--frames N] [--attention MODEL]

Builds the core ``withme ros --scene hri2016`` runs (:func:`withme.cli.ros.build_core`)
and feeds it the video's frames one after the other (no bus, no clock), timing each frame
and, inside it, the stages that can be slow: face detection (both detectors), the face
mesh network (once per face meshed), re-identification by appearance (dlib's descriptor,
once per face described), and the rest of the step (person tracking, focus, the attention
model, W). Prints the load average, a table of the stages (milliseconds per frame: median,
p99, max, and the share of all time), and the slowest frames with their breakdown and the
number of faces. ``--ahead``: the pending face samples described between frames (as the
node does while no image waits). Pin it to one core to see the node's budget:
``taskset -c 1 python ...``.
Default video: the Hamilton clip of the shared data (4-7 faces).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

DEFAULT_VIDEO = Path(__file__).resolve().parents[2] / "shared" / "data" / "videos" / \
    "face_recognition_short_hamilton_clip.mp4"


class StageClock:
    """Milliseconds spent in wrapped methods, per stage, for the current frame."""

    def __init__(self) -> None:
        self.now: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, obj: Any, method: str, stage: str) -> None:
        inner = getattr(obj, method)

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.now[stage] += 1000 * (time.perf_counter() - t0)
                self.calls[stage] += 1

        setattr(obj, method, timed)

    def take(self) -> tuple[dict[str, float], dict[str, int]]:
        out, calls = dict(self.now), dict(self.calls)
        self.now.clear()
        self.calls.clear()
        return out, calls


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", nargs="?", default=str(DEFAULT_VIDEO))
    parser.add_argument("--frames", type=int, default=0, help="at most N frames (0: all)")
    parser.add_argument("--attention", default=None, help="attention model (withme's default)")
    parser.add_argument("--ahead", action="store_true",
                        help="between frames, describe the pending face samples ahead (as "
                        "the node does while no image waits; not counted in the frames)")
    args = parser.parse_args(argv)

    from withme.cli.ros import DEFAULTS, build_core
    from withme.io.video import open_source

    core, _ = build_core({**DEFAULTS, "scene": "hri2016", "attention": args.attention})
    clock = StageClock()
    est = core.estimator
    for name in ("detector", "near_detector"):
        if hasattr(est, name):
            clock.wrap(getattr(est, name), "detect", "detection")
    if hasattr(est, "landmarker"):
        clock.wrap(est.landmarker, "mesh", "face mesh")
    appearance = getattr(core.persons, "appearance", None)
    if appearance is not None:
        clock.wrap(appearance, "describe", "re-identification")
        clock.wrap(appearance, "sample", "re-identification")
    clock.wrap(est, "estimate", "head pose (all)")
    clock.wrap(core.persons, "assign", "person tracking (all)")
    rows: list[tuple[int, float, dict[str, float], dict[str, int], int]] = []
    for index, t, image in open_source(args.video):
        if args.frames and index >= args.frames:
            break
        t0 = time.perf_counter()
        frame = core.process(image, t, index)
        total = 1000 * (time.perf_counter() - t0)
        stages, calls = clock.take()
        faces = sum(p.pose is not None for p in frame.persons)
        rows.append((index, total, stages, calls, faces))
        while args.ahead and core.persons.describe_ahead():
            pass
        clock.take()  # the time between frames is not the frame's
    rows = rows[5:]  # the first frames load the models
    load = os.getloadavg()
    mode = " --ahead" if args.ahead else ""
    print(f"{args.video}: {len(rows)} frames (after 5 of warm-up){mode}; load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; cores {os.cpu_count()}, affinity "
          f"{sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}")
    totals = np.array([r[1] for r in rows])
    names = ["head pose (all)", "detection", "face mesh", "person tracking (all)",
             "re-identification"]

    def rest(r: Any) -> float:
        return r[1] - r[2].get("head pose (all)", 0.0) - r[2].get("person tracking (all)", 0.0)

    print(f"{'stage (ms per frame)':28s} {'median':>8s} {'p99':>8s} {'max':>8s} {'share':>7s}")
    for name in [*names, "rest of the step", "frame"]:
        if name == "frame":
            v = totals
        elif name == "rest of the step":
            v = np.array([rest(r) for r in rows])
        else:
            v = np.array([r[2].get(name, 0.0) for r in rows])
        print(f"{name:28s} {np.median(v):8.2f} {np.percentile(v, 99):8.2f} {v.max():8.2f} "
              f"{v.sum() / totals.sum():7.1%}")
    over = int((totals > 100).sum())
    print(f"frames over 100 ms: {over} of {len(rows)}")
    print("slowest frames: index faces total | detection (calls) mesh (calls) "
          "re-id (calls) rest")
    for r in sorted(rows, key=lambda r: -r[1])[:8]:
        s, c = r[2], r[3]
        print(f"  {r[0]:5d} {r[4]:5d} {r[1]:7.1f} | {s.get('detection', 0):7.1f} "
              f"({c.get('detection', 0)}) {s.get('face mesh', 0):7.1f} "
              f"({c.get('face mesh', 0)}) {s.get('re-identification', 0):7.1f} "
              f"({c.get('re-identification', 0)}) {rest(r):7.1f}")
    print(f"frame_median_ms={np.median(totals):.2f} frame_p99_ms={np.percentile(totals, 99):.2f} "
          f"frame_max_ms={totals.max():.2f} frames_over_100ms={over} "
          f"descriptors={core.persons.descriptors_computed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
