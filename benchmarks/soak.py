"""Soak test of ``withme track``: many minutes of tracking with live phase changes, printing
memory and frames per second over time.

Usage: python benchmarks/soak.py [--minutes 10] [--every 30] [--size 320x240] [--out DIR]

The frames: the built-in demo video (:func:`withme.synthetic.session.demo_frames`, a real photo that
scikit-image ships, moved and tilted) looped for as long as asked, video time running on at
10 fps; head pose with the default method, the session folder written and flushed as
``withme track`` writes it (``pose.csv``, ``focus.csv``, ``withmeness.csv``, live
``phases.csv``), the annotated video too (``--annotate``, fragmented MP4). A thread pushes a
phase change every 7 s of wall time (as a robot controller on ``--phases -`` would), cycling
through the ``hri2016`` phases. Single-threaded (``OMP_NUM_THREADS=1``).

Every ``--every`` seconds one row: elapsed time, frames, frames per second over the interval,
resident memory (MiB, ``/proc/self/statm``), and its change since the end of the first
interval (the warm-up: models loaded, buffers sized). The last line is
``soak: minutes=... frames=... fps=... rss_first=... rss_last=... rss_max_growth_mib=...``;
the target is a growth within 5 MiB.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import itertools  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402


def rss_mib() -> float:
    """Resident set size of this process, MiB."""
    with open("/proc/self/statm", encoding="ascii") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def looped_frames(seconds: float, size: tuple[int, int],
                  fps: float = 10.0) -> Iterator[tuple[int, float, NDArray[np.uint8]]]:
    """The demo video (60 frames) again and again, video time running on, for ``seconds``
    of wall time."""
    from withme.synthetic.session import demo_frames

    clip = [img for _, _, img in demo_frames(60, fps, size)]
    end = time.monotonic() + seconds
    for index in itertools.count():
        if time.monotonic() >= end:
            return
        yield index, index / fps, clip[index % len(clip)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--minutes", type=float, default=10.0)
    parser.add_argument("--every", type=float, default=30.0, help="seconds between rows")
    parser.add_argument("--size", default="320x240", help="frame size WxH")
    parser.add_argument("--out", type=Path, default=None, help="session folder (default: temp)")
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.split("x"))

    from withme.data.config import load_preset
    from withme.data.phases import PhaseFeed
    from withme.pipeline.track import run_tracker

    phases = list(load_preset("hri2016").phases)
    feed = PhaseFeed()
    stop = threading.Event()

    def controller() -> None:
        for k in itertools.count():
            if stop.wait(7.0):
                return
            feed.push(phases[k % len(phases)] if k % 5 != 4 else None)

    rows: list[tuple[float, int, float, float]] = []
    state = {"t0": time.monotonic(), "last": time.monotonic(), "frames": 0, "last_frames": 0}
    print(f"{'elapsed s':>9} {'frames':>8} {'fps':>6} {'RSS MiB':>8} {'growth':>7}", flush=True)

    def on_frame(_frame: object) -> None:
        state["frames"] += 1
        now = time.monotonic()
        if now - state["last"] >= args.every:
            fps = (state["frames"] - state["last_frames"]) / (now - state["last"])
            rss = rss_mib()
            rows.append((now - state["t0"], state["frames"], fps, rss))
            growth = rss - rows[0][3]
            print(f"{now - state['t0']:9.0f} {state['frames']:8d} {fps:6.1f} {rss:8.1f} "
                  f"{growth:+7.1f}", flush=True)
            state["last"], state["last_frames"] = now, state["frames"]

    thread = threading.Thread(target=controller, daemon=True)
    thread.start()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "soak"
        summary = run_tracker(
            looped_frames(args.minutes * 60, (w, h)), "hri2016", "hri2016", out,
            phases=feed, annotate=out / "annotated.mp4", progress=False, on_frame=on_frame,
        )
        size = sum(p.stat().st_size for p in out.iterdir()) / 2**20
    stop.set()
    first = rows[0][3] if rows else rss_mib()
    last = rows[-1][3] if rows else rss_mib()
    growth = max((r[3] - first for r in rows), default=0.0)
    print(f"session folder: {size:.1f} MiB written")
    print(f"soak: minutes={args.minutes:g} frames={summary.frames} fps={summary.fps:.1f} "
          f"rss_first={first:.1f} rss_last={last:.1f} rss_max_growth_mib={growth:.1f}")


if __name__ == "__main__":
    main()
