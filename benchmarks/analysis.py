"""Speed of the offline analysis, against straightforward per-tick loops in the same run.

Usage: python benchmarks/analysis.py [HRI2016_DIR]   (default: ../shared/data/hri2016)

Prints a table: the four shared sessions analysed end to end (parsing of the robot logs
and ELAN files included, imports excluded and reported apart), the block bootstrap of every
measure (1,000 resamples per session), and the 30 s / 1 s sliding with-me-ness of a
20-minute session; each beside a straightforward Python loop that computes the same
numbers (per tick, or per resample), with the ratio. Then the report's four session
figures (SVG and PNG, :mod:`withme.report.sessionfigure`) beside the same figures drawn with
matplotlib (:func:`withme.report.plots.plot_session`, PNG and SVG: what the report did before),
matplotlib's import apart. Medians over repeats, in CPU seconds of the process.

Then the whole command as a user runs it, as separate processes pinned to one core
(``taskset -c 0`` where available): ``withme analyze`` on the four sessions as typed (progress
bars and the table), and with ``--quiet`` with the report and with ``--no-report``, wall
and CPU seconds, beside the measures alone (in process).
On a shared machine the CPU seconds are the ones to hold against a one-core budget; the
load average is printed beside them.
"""

from __future__ import annotations

import math
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

T_IMPORT = time.process_time()
from withme.data.config import load_preset  # noqa: E402
from withme.data.session import SessionData  # noqa: E402
from withme.data.timeline import UNKNOWN, FocusTimeline, filter_gaze_shifts  # noqa: E402
from withme.evaluation.study import analyze_session  # noqa: E402
from withme.io.session import load_session  # noqa: E402
from withme.withmeness.hard import sliding_withmeness  # noqa: E402

T_IMPORT = time.process_time() - T_IMPORT


def median_time(fn: Callable[[], object], repeats: int) -> float:
    """Median CPU seconds of this process (``time.process_time``: on a machine shared with
    other jobs the wall time measures the others too)."""
    times = []
    for _ in range(repeats):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return statistics.median(times)


def loop_withmeness(focus: list[int], expected: list[int], lo: int, hi: int) -> float:
    d_e = d_w = 0
    for k in range(lo, hi):
        f, e = focus[k], expected[k]
        if e > 0 and f != UNKNOWN:
            d_e += 1
            if f > 0 and f & e:
                d_w += 1
    return d_w / d_e if d_e else math.nan


def loop_sliding(focus: list[int], expected: list[int], wt: int, st: int) -> list[float]:
    return [loop_withmeness(focus, expected, i, i + wt) for i in range(0, len(focus) - wt + 1, st)]


def loop_session(data: SessionData, expected: list[int]) -> tuple[float, ...]:
    """The paper's per-session measures with plain loops (parsing done by withme)."""
    robot = filter_gaze_shifts(data.robot).codes.tolist()
    assert data.coding is not None
    coding = data.coding.codes.tolist()
    n = len(robot)
    same = both = 0
    for k in range(n):
        if robot[k] != UNKNOWN and coding[k] != UNKNOWN:
            both += 1
            same += robot[k] == coding[k]
    return (
        loop_withmeness(robot, expected, 0, n),
        loop_withmeness(coding, expected, 0, n),
        same / both,
        *loop_sliding(robot, expected, 300, 10)[:1],
        *loop_sliding(coding, expected, 300, 10)[:1],
    )


def loop_bootstrap(data: SessionData, expected: np.ndarray, block: int, resamples: int) -> float:
    """The same circular block bootstrap, one resample at a time (the loop baseline):
    resample the ticks' indices block by block, then W robot, W coding and agreement."""
    from withme.withmeness.hard import tick_indicators

    assert data.coding is not None
    rng = np.random.default_rng(0)
    n = len(data.robot)
    c_r, w_r = tick_indicators(data.robot.codes, expected)
    c_t, w_t = tick_indicators(data.coding.codes, expected)
    both = data.robot.known & data.coding.known
    agree = both & (data.robot.codes == data.coding.codes)
    out = 0.0
    for _ in range(resamples):
        starts = rng.integers(0, n, size=max(1, round(n / block)))
        idx = (starts[:, None] + np.arange(block)[None, :]).ravel() % n
        out += w_r[idx].sum() / max(c_r[idx].sum(), 1) + w_t[idx].sum() / max(c_t[idx].sum(), 1)
        out += agree[idx].sum() / max(both[idx].sum(), 1)
    return out


def run_command(args: list[str], repeats: int) -> tuple[float, float]:
    """Median wall and CPU seconds of ``withme ARGS`` as a process (on core 0 if possible)."""
    exe = shutil.which("withme", path=str(Path(sys.executable).parent)) or "withme"
    pin = ["taskset", "-c", "0"] if shutil.which("taskset") else []
    walls, cpus = [], []
    for _ in range(repeats):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        subprocess.run([*pin, exe, *args], check=True, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONWARNINGS": "ignore"})
        walls.append(time.perf_counter() - t)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpus.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("../shared/data/hri2016")
    folders = sorted(root.glob("subject_*"))
    cfg = load_preset("hri2016")
    warnings.simplefilter("ignore")
    rows: list[tuple[str, float, float]] = []
    if folders:

        def ours() -> None:
            for f in folders:
                analyze_session(load_session(f, cfg), cfg, resamples=0)

        ours()  # warm the lazy imports (pympi)
        t_ours = median_time(ours, 7)
        sessions = [load_session(f, cfg) for f in folders]
        expected = [s.expected(cfg).tolist() for s in sessions]

        def baseline() -> None:
            for f, exp in zip(folders, expected, strict=True):
                loop_session(load_session(f, cfg), exp)

        t_loop = median_time(baseline, 3)
        rows.append((f"{len(folders)} sessions, parse + point measures", t_ours, t_loop))

        def with_bootstrap() -> None:
            for s in sessions:
                analyze_session(s, cfg, resamples=1000)

        def without() -> None:
            for s in sessions:
                analyze_session(s, cfg, resamples=0)

        t_boot = median_time(with_bootstrap, 5) - median_time(without, 5)
        blocks = [analyze_session(s, cfg).block_ticks for s in sessions]
        exp_arrays = [s.expected(cfg) for s in sessions]
        t_boot_loop = 20 * median_time(lambda: [
            loop_bootstrap(s, e, b, 50) for s, e, b in zip(sessions, exp_arrays, blocks,
                                                           strict=True)], 3)
        rows.append((f"bootstrap, 1000 resamples x {len(sessions)}", t_boot, t_boot_loop))
    else:
        print(f"(no sessions under {root}: session timing skipped)")

    rng = np.random.default_rng(0)
    n = 20 * 60 * 10  # 20 minutes of 0.1 s ticks
    codes = rng.choice([UNKNOWN, 0, 1, 2, 4], size=n, p=[0.1, 0.2, 0.3, 0.2, 0.2])
    focus = FocusTimeline(("A", "B", "C"), codes, 0.1)
    exp_arr = np.repeat(rng.choice([0, 1, 3, 6], size=n // 600 + 1), 600)[:n]
    t_sliding = median_time(lambda: sliding_withmeness(focus, exp_arr, 30.0, 1.0), 50)
    f_list, e_list = codes.tolist(), exp_arr.tolist()
    t_sliding_loop = median_time(lambda: loop_sliding(f_list, e_list, 300, 10), 3)
    ours_w = sliding_withmeness(focus, exp_arr, 30.0, 1.0).w
    assert np.allclose(ours_w, loop_sliding(f_list, e_list, 300, 10), equal_nan=True)
    rows.append(("20-min sliding W (30 s, 1 s step)", t_sliding, t_sliding_loop))

    figure_rows: list[tuple[str, float, float]] = []
    t_mpl_import = math.nan
    if folders:
        results = [analyze_session(s, cfg, resamples=0) for s in sessions]
        with tempfile.TemporaryDirectory() as tmp:
            from withme.report.sessionfigure import write_session_figure

            def ours_figures() -> None:
                for k, r in enumerate(results):
                    write_session_figure(r, Path(tmp) / f"ours{k}")

            ours_figures()  # warm Pillow's import and fonts
            t_figs = median_time(ours_figures, 5)
            t = time.process_time()
            from withme.report.plots import plot_session, save_figure

            t_mpl_import = time.process_time() - t

            def mpl_figures() -> None:
                for k, r in enumerate(results):
                    fig, _ = plot_session(r)
                    save_figure(fig, Path(tmp) / f"mpl{k}")

            t_mpl = median_time(mpl_figures, 3)
        figure_rows.append((f"{len(results)} session figures, SVG + PNG", t_figs, t_mpl))

    print(f"imports of withme (once per process, not counted below): {T_IMPORT * 1e3:.0f} ms")
    print(f"{'task':<40} {'withme ms':>10} {'loop ms':>10} {'speed-up':>9}")
    for name, ours_t, loop_t in rows:
        print(f"{name:<40} {ours_t * 1e3:10.2f} {loop_t * 1e3:10.1f} {loop_t / ours_t:8.0f}x")
    if figure_rows:
        print(f"\n{'figures':<40} {'withme ms':>10} {'mpl ms':>10} {'speed-up':>9}")
        for name, ours_t, mpl_t in figure_rows:
            print(f"{name:<40} {ours_t * 1e3:10.2f} {mpl_t * 1e3:10.1f} {mpl_t / ours_t:8.0f}x")
        print(f"(matplotlib's import, not counted: {t_mpl_import * 1e3:.0f} ms; withme analyze "
              "no longer imports it)")
    if folders:
        t_all = median_time(lambda: [analyze_session(load_session(f, cfg), cfg)
                                     for f in folders], 5)
        with tempfile.TemporaryDirectory() as tmp:
            base = ["analyze", *map(str, folders), "--preset", "hri2016", "--quiet", "--out"]
            report = run_command([*base, f"{tmp}/a"], 5)
            tables = run_command([*base, f"{tmp}/b", "--no-report"], 5)
            # as typed on a terminal: the bars drawn (--progress, stderr being a pipe here)
            chatty = run_command([("--progress" if a == "--quiet" else a) for a in base]
                                 + [f"{tmp}/c"], 5)
        pinned = "pinned to core 0" if shutil.which("taskset") else "not pinned"
        load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
        print(f"\nwhole command, one process each ({pinned}), {len(folders)} sessions, "
              f"median of 5 (load average {load} on {os.cpu_count()} cores):")
        print(f"{'':<40} {'wall s':>8} {'CPU s':>8}")
        print(f"{'withme analyze (report, progress, table)':<40} {chatty[0]:8.2f} "
              f"{chatty[1]:8.2f}")
        print(f"{'withme analyze --quiet (report)':<40} {report[0]:8.2f} {report[1]:8.2f}")
        print(f"{'withme analyze --quiet --no-report':<40} {tables[0]:8.2f} {tables[1]:8.2f}")
        print(f"{'measures alone (in process, with CIs)':<40} {t_all:8.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
