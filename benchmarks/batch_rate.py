"""How much ``--rate 10`` changes the focus, against processing every frame, on real clips.

Usage: python benchmarks/batch_rate.py [VIDEO_DIR] [--rate 10] [--scene hri2016]

For every video of VIDEO_DIR (default ``../shared/data/videos``), ``withme track`` runs three
times through the batch's own tracking call (:func:`withme.batch.session.track`):

* ``every``: every frame, the default estimator (the reference);
* ``rate``: at most RATE frames per second, the keyframe interval scaled as ``withme batch
  --rate`` does (:func:`~withme.batch.session.estimator_for_rate`: the same interval in
  seconds, e.g. FaceMesh on every processed frame at 10 Hz);
* ``rate-raw``: the same frames, the estimator left as for every frame (its keyframe
  interval counted in frames, so 3 times longer in seconds at 10 Hz on 30 fps video).

Both focus logs are put on a 0.1 s grid (samples held 0.5 s, as ``withme analyze`` does)
and compared tick by tick over the ticks where both have someone in view: ``agree %`` is the
share where everybody in view has the same set of targets (the focus of each person in
view, whatever their ids; ``ids e/r``: the person ids each run gave). ``known`` is the share
of ticks with someone in view in each run; ``|dyaw|``, ``|dpitch|`` the median absolute
difference (degrees) of the head pose on the frames both runs processed, where each has
exactly one face.
``cpu ms/s`` is the CPU time (this process, ``time.process_time``: decoding, pose, focus,
logs) per second of video of each run, every / rate / rate-raw, which other work on the
machine changes little. The last line is ``agree_pct=<rate, all clips>
agree_raw_pct=<rate-raw, all clips> cpu_every=... cpu_rate=... cpu_raw=...`` (ms per
second of video over all clips).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import csv  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _ticks(path: Path, dt: float = 0.1, max_hold: float = 0.5) -> tuple[list[str | None], int]:
    """The focus of everybody in view on ticks of ``dt`` s, by sample-and-hold (at most
    ``max_hold`` s) as the analysis does, independent of how persons are numbered: per tick
    the sorted focus of each person in view at the latest frame (each a sorted ``|``-joined
    set of targets, ``""`` = other), None when nobody is in view. Reads ``t,targets`` and
    ``t,person,targets`` logs. Also the number of person ids in the log."""
    frames: dict[float, list[str]] = {}
    persons: set[str] = set()
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            seen = frames.setdefault(float(r["t"]), [])
            persons.add(r.get("person", ""))
            if r["targets"] != "?":
                seen.append("|".join(sorted(x for x in r["targets"].split("|") if x)))
    if not frames:
        return [], 0
    times = np.array(sorted(frames))
    n = int(times[-1] / dt + 1e-9) + 1
    out: list[str | None] = []
    for i in range(n):
        k = int(np.searchsorted(times, i * dt + 1e-9, side="right")) - 1
        focus = frames[float(times[k])] if k >= 0 else []
        if k < 0 or i * dt - times[k] > max_hold + 1e-9 or not focus:
            out.append(None)
        else:
            out.append(" + ".join(sorted(focus)))
    return out, len(persons)


def _poses(path: Path) -> dict[int, tuple[float, float]]:
    """frame -> (yaw, pitch) of the frames with exactly one face."""
    rows: dict[int, list[tuple[float, float]]] = {}
    with path.open(newline="") as f:
        for r in csv.DictReader(f):
            rows.setdefault(int(r["frame"]), []).append((float(r["yaw"]), float(r["pitch"])))
    return {k: v[0] for k, v in rows.items() if len(v) == 1}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("videos", nargs="?", type=Path,
                        default=ROOT.parent / "shared" / "data" / "videos")
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--scene", default="hri2016")
    args = parser.parse_args(argv)

    from withme.batch.session import BatchSettings, estimator_for_rate, limit_threads, track
    from withme.data.config import load_preset
    from withme.io.scenefile import load_scene
    from withme.io.video import VIDEO_SUFFIXES, open_source
    from withme.pose import DEFAULT_METHOD, create_estimator

    limit_threads()
    warnings.simplefilter("ignore")
    config = load_preset("hri2016")
    scene = load_scene(args.scene)
    settings = BatchSettings(rate=args.rate)
    videos = sorted(p for p in args.videos.iterdir() if p.suffix.lower() in VIDEO_SUFFIXES)
    if not videos:
        raise SystemExit(f"error: {args.videos}: no videos")
    print(f"--rate {args.rate:g} against every frame; focus on the 0.1 s grid (hri2016)")
    head = (f"{'video':42} {'fps':>5} {'frames':>6} {'kept':>5} {'ticks':>5} "
            f"{'known e/r':>10} {'agree %':>8} {'raw %':>7} {'|dyaw|':>7} {'|dpitch|':>8} "
            f"{'raw |dyaw|':>10} {'cpu ms/s e/r/raw':>17} {'ids e/r':>7}")
    print(head)
    totals = {"rate": [0, 0], "rate-raw": [0, 0]}
    cpu_total = {"every": 0.0, "rate": 0.0, "rate-raw": 0.0}
    video_seconds = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for video in videos:
            logs: dict[str, Path] = {}
            cpu: dict[str, float] = {}
            kept = 0
            for run in ("every", "rate", "rate-raw"):
                c0 = time.process_time()
                src = open_source(video).with_decoder_threads(1)  # as a batch worker
                rate = None if run == "every" else args.rate
                if run == "rate":
                    est = estimator_for_rate(None, None, rate, src.fps)
                else:
                    est = create_estimator(DEFAULT_METHOD, None)
                out = Path(tmp) / video.stem / run
                frames, _ = track(src.at_rate(rate), scene, config, out, phases=None,
                                  estimator=est, settings=settings,
                                  on_frame=lambda i, f: None)
                if run == "rate":
                    kept = frames
                close = getattr(est, "close", None)
                if close is not None:
                    close()
                cpu[run] = time.process_time() - c0
                cpu_total[run] += cpu[run]
                logs[run] = out
            duration = (src.frame_count or 0) / src.fps
            video_seconds += duration
            every, ids_every = _ticks(logs["every"] / "focus.csv")
            pe = _poses(logs["every"] / "pose.csv")
            cells = []
            for run in ("rate", "rate-raw"):
                other, ids = _ticks(logs[run] / "focus.csv")
                if run == "rate":
                    ids_rate = ids
                n = min(len(every), len(other))
                both = [i for i in range(n) if every[i] is not None and other[i] is not None]
                same = sum(every[i] == other[i] for i in both)
                totals[run][0] += same
                totals[run][1] += len(both)
                pr = _poses(logs[run] / "pose.csv")
                common = sorted(set(pe) & set(pr))
                dy = [abs(pe[k][0] - pr[k][0]) for k in common]
                dp = [abs(pe[k][1] - pr[k][1]) for k in common]
                cells.append((100 * same / len(both) if both else float("nan"),
                              float(np.median(dy)) if dy else float("nan"),
                              float(np.median(dp)) if dp else float("nan"),
                              float(np.mean([x is not None for x in other[:n]]))))
            (a, dy, dp, known_r), (a_raw, dy_raw, _, _) = cells
            print(f"{video.name:42} {src.fps:5.1f} {src.frame_count or 0:6d} {kept:5d} "
                  f"{len(every):5d} {100 * np.mean([x is not None for x in every]):4.0f}/"
                  f"{100 * known_r:<4.0f} "
                  f"{a:8.1f} {a_raw:7.1f} {dy:7.2f} {dp:8.2f} {dy_raw:10.2f} "
                  + "/".join(f"{1e3 * cpu[r] / duration:.0f}" for r in cpu).rjust(17)
                  + f" {ids_every:>3}/{ids_rate:<3}")
    agree = 100 * totals["rate"][0] / max(totals["rate"][1], 1)
    raw = 100 * totals["rate-raw"][0] / max(totals["rate-raw"][1], 1)
    per = {r: 1e3 * c / video_seconds for r, c in cpu_total.items()}
    print(f"agree_pct={agree:.1f} agree_raw_pct={raw:.1f} cpu_every={per['every']:.0f} "
          f"cpu_rate={per['rate']:.0f} cpu_raw={per['rate-raw']:.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
