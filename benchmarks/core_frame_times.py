"""Where the slow frames of ``withme ros`` go: the node's core, offline, frame by frame.

Usage:
    python benchmarks/core_frame_times.py [VIDEO] [--frames N] [--attention MODEL]
        [--method NAME] [--budget K] [--ahead]

Builds the core ``withme ros --scene hri2016`` runs (:func:`withme.cli.ros.build_core`,
which computes at most ``DESCRIBE_BUDGET`` face descriptors a frame) twice: **after**, with
``--budget K`` descriptors a frame (default: the node's), and **before**, without a bound
(each new track compared in the frame it starts, as before the budget). Both are fed the
video's frames one after the other (no bus, no clock), interleaved (before and after on each
frame, in alternating order, so that the machine's load falls on both alike), timing each
frame in wall time and in CPU time of the thread (``time.thread_time``: what the load of a
shared machine does not inflate) and, inside it, the stages that can be slow: face detection
(both detectors), the face mesh network (once per face meshed), re-identification by
appearance (dlib's descriptor, once per face described), and the rest of the step (person
tracking, focus, the attention model, W). Prints the load average; per-frame wall and CPU
time (median, p99, max, frames over 100 ms) before and after; what the budget changes in the
results (frames with a face reported, faces reported, person ids created, faces whose person
or pose differs, frames faces waited for their person); a table of the stages after (milliseconds
per frame: median, p99, max, and the share of all time); and the slowest frames of each with
their breakdown and the number of faces. ``--ahead``: the pending face samples described
between frames (as the node does while no image waits). Pin it to one core to see the
node's budget: ``taskset -c 1 python ...``.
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


def instrument(core: Any) -> StageClock:
    """A clock on the core's slow stages."""
    clock = StageClock()
    est = core.estimator
    for name in ("detector", "near_detector", "_detector"):
        if hasattr(est, name) and hasattr(getattr(est, name), "detect"):
            clock.wrap(getattr(est, name), "detect", "detection")
    if hasattr(est, "_detect"):  # paper: dlib's HOG
        clock.wrap(est, "_detect", "detection")
    if hasattr(est, "landmarker"):
        clock.wrap(est.landmarker, "mesh", "face mesh")
    appearance = getattr(core.persons, "appearance", None)
    if appearance is not None:
        clock.wrap(appearance, "describe", "re-identification")
        clock.wrap(appearance, "sample", "re-identification")
    clock.wrap(est, "estimate", "head pose (all)")
    clock.wrap(core.persons, "assign", "person tracking (all)")
    return clock


Row = tuple[int, float, float, dict[str, float], dict[str, int], int]


def stats(values: Any) -> str:
    v = np.asarray(values, dtype=np.float64)
    over = int((v > 100).sum())
    return f"{np.median(v):8.2f} {np.percentile(v, 99):8.2f} {v.max():8.2f} {over:6d}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", nargs="?", default=str(DEFAULT_VIDEO))
    parser.add_argument("--frames", type=int, default=0, help="at most N frames (0: all)")
    parser.add_argument("--attention", default=None, help="attention model (withme's default)")
    parser.add_argument("--method", default=None, help="head-pose method (withme's default)")
    parser.add_argument("--budget", type=int, default=None,
                        help="descriptors a frame after (default: the node's DESCRIBE_BUDGET)")
    parser.add_argument("--ahead", action="store_true",
                        help="between frames, describe the pending face samples ahead (as "
                        "the node does while no image waits; not counted in the frames)")
    args = parser.parse_args(argv)

    from withme.cli.ros import DEFAULTS, build_core
    from withme.io.video import open_source

    settings = {**DEFAULTS, "scene": "hri2016", "attention": args.attention,
                "method": args.method}
    cores = {}
    for run in ("before", "after"):
        core, _ = build_core(settings)
        core.persons.describe_budget = None if run == "before" else (
            args.budget or core.persons.describe_budget)
        cores[run] = core
    budget = cores["after"].persons.describe_budget
    clocks = {run: instrument(core) for run, core in cores.items()}
    rows: dict[str, list[Row]] = {"before": [], "after": []}
    persons: dict[str, list[dict[int, int]]] = {"before": [], "after": []}
    poses: dict[str, list[dict[int, Any]]] = {"before": [], "after": []}
    for index, t, image in open_source(args.video):
        if args.frames and index >= args.frames:
            break
        for run in (("before", "after") if index % 2 else ("after", "before")):
            core, clock = cores[run], clocks[run]
            t0, c0 = time.perf_counter(), time.thread_time()
            frame = core.process(image, t, index)
            wall, cpu = 1000 * (time.perf_counter() - t0), 1000 * (time.thread_time() - c0)
            stages, calls = clock.take()
            seen = {int(p.pose.face_id): p.person for p in frame.persons if p.pose is not None}
            rows[run].append((index, wall, cpu, stages, calls, len(seen)))
            persons[run].append(seen)
            poses[run].append({int(p.pose.face_id): np.concatenate(
                [np.ravel(p.pose.rotation), np.ravel(p.pose.translation)])
                for p in frame.persons if p.pose is not None})
            while args.ahead and core.persons.describe_ahead():
                pass
            clock.take()  # the time between frames is not the frame's
    load = os.getloadavg()
    mode = " --ahead" if args.ahead else ""
    n = len(rows["after"]) - 5
    print(f"{args.video}: {n} frames (after 5 of warm-up){mode}; method "
          f"{getattr(cores['after'].estimator, 'name', '?')}; load average "
          f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; cores {os.cpu_count()}, affinity "
          f"{sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else '?'}")
    print(f"{'per frame (ms)':34s} {'median':>8s} {'p99':>8s} {'max':>8s} {'>100ms':>6s}")
    for run in ("before", "after"):
        label = "no bound" if run == "before" else f"at most {budget} descriptor(s) a frame"
        r = rows[run][5:]  # the first frames load the models
        print(f"{run + ', wall (' + label + ')':34s} {stats([x[1] for x in r])}")
        print(f"{run + ', CPU of the thread':34s} {stats([x[2] for x in r])}")
    print("results (all frames)            before    after")
    faces = persons
    same = sum(1 for a, b in zip(faces["before"], faces["after"], strict=True)
               for fid, pid in b.items() if fid in a and a[fid] != pid)
    lines = [
        ("frames with a face reported", *(sum(1 for f in faces[r] if f) for r in cores)),
        ("faces reported", *(sum(len(f) for f in faces[r]) for r in cores)),
        ("person ids created", *(len(cores[r].persons.known) for r in cores)),
        ("descriptors computed", *(cores[r].persons.descriptors_computed for r in cores)),
        ("frames faces waited", *(cores[r].persons.waited for r in cores)),
    ]
    for name, a, b in lines:
        print(f"  {name:28s} {a:8d} {b:8d}")
    moved = sum(1 for a, b in zip(poses["before"], poses["after"], strict=True)
                for fid, v in b.items() if fid in a and not np.array_equal(a[fid], v))
    print(f"  {'faces whose person differs':28s} {'':8s} {same:8d}")
    print(f"  {'faces whose pose differs':28s} {'':8s} {moved:8d}")
    r = rows["after"][5:]
    totals = np.array([x[1] for x in r])
    names = ["head pose (all)", "detection", "face mesh", "person tracking (all)",
             "re-identification"]

    def rest(x: Row) -> float:
        return x[1] - x[3].get("head pose (all)", 0.0) - x[3].get("person tracking (all)", 0.0)

    print(f"{'stage after (ms per frame)':28s} {'median':>8s} {'p99':>8s} {'max':>8s} "
          f"{'share':>7s}")
    for name in [*names, "rest of the step", "frame"]:
        if name == "frame":
            v = totals
        elif name == "rest of the step":
            v = np.array([rest(x) for x in r])
        else:
            v = np.array([x[3].get(name, 0.0) for x in r])
        print(f"{name:28s} {np.median(v):8.2f} {np.percentile(v, 99):8.2f} {v.max():8.2f} "
              f"{v.sum() / totals.sum():7.1%}")
    for run in ("before", "after"):
        print(f"slowest frames {run} (by CPU): index faces wall CPU | detection (calls) "
              "mesh (calls) re-id (calls) rest")
        for x in sorted(rows[run][5:], key=lambda x: -x[2])[:6]:
            st, c = x[3], x[4]
            print(f"  {x[0]:5d} {x[5]:5d} {x[1]:7.1f} {x[2]:7.1f} | {st.get('detection', 0):7.1f} "
                  f"({c.get('detection', 0)}) {st.get('face mesh', 0):7.1f} "
                  f"({c.get('face mesh', 0)}) {st.get('re-identification', 0):7.1f} "
                  f"({c.get('re-identification', 0)}) {rest(x):7.1f}")
    for run in ("before", "after"):
        w = np.array([x[1] for x in rows[run][5:]])
        c = np.array([x[2] for x in rows[run][5:]])
        print(f"{run}: frame_median_ms={np.median(w):.2f} frame_p99_ms={np.percentile(w, 99):.2f} "
              f"frame_max_ms={w.max():.2f} cpu_max_ms={c.max():.2f} "
              f"frames_over_100ms={int((w > 100).sum())} cpu_over_100ms={int((c > 100).sum())} "
              f"descriptors={cores[run].persons.descriptors_computed}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
