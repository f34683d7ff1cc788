"""The live view's cost: the pipeline's per-frame cost with 0, 1 and 3 pages open, and the
frame-to-page latency.

Usage: python benchmarks/live_view.py [--frames N] [--browsers 0,1,3,0] [--repeat R]

The generated two-person video (:func:`withme.synthetic.session.two_person_video`, 10 frames/s,
rendered once, in memory) is played at its own rate (:func:`withme.pipeline.track.paced`) through
the real pipeline (the default head-pose estimator, persons, attention, W) into a
:class:`~withme.web.livestate.LiveView` served on 127.0.0.1 (:func:`withme.web.liveapp.
serve_live`). A page is a separate process (this script with ``--client``) that reads what
the browser reads: the MJPEG image stream and the server-sent state events, from before
the first frame to the run's end.

The settings run interleaved, ``R`` rounds of ``0, 1, 3, 0`` (after one discarded warm-up
run), so that a change in the machine's load falls on every setting alike; the second run
without pages of each round, compared with the first, shows how closely two runs of the
same setting agree (the measurement's resolution). Measured inside the process, per frame
(the first :data:`SKIP` frames of a run left out):

* ``CPU``: the CPU time of the pipeline's thread (``time.thread_time``) from the frame's
  release by the source to the end of its sinks: the work the pipeline did for the frame,
  whatever else ran on the machine;
* ``wall``: the wall time of the same span (pacing sleeps excluded), which also holds the
  waits for a core and for the interpreter's lock;
* ``waiting for a core``: the time the pipeline's thread was ready to run but had no core
  in that span (Linux's ``/proc/thread-self/schedstat``): the machine's load, the pages'
  processes among it; ``waiting for other threads``: the rest of the wall time, neither on
  a core nor waiting for one (for the interpreter's lock that the server's threads hold,
  the view's lock, the libraries' worker threads); ``wall less waiting for a core``: what
  the frame takes where a core is free (on a core plus waiting for other threads);
* ``sink``: the wall time of the live view's ``write`` alone;
* ``server``: the CPU time of the rest of the process per frame (the server's threads, and
  the libraries' own threads of the pipeline: the run without pages has those only);
  ``drawing``: the CPU time of the drawing process per frame (Linux's ``/proc``);
* ``latency``: from the frame's arrival in the sink to its image's last byte at a page
  (``X-Frame-Time`` to receipt, one clock: one machine), over all pages and rounds.

Per setting it prints, for CPU, wall and wall less waiting for a core, the median over the
rounds of each run's median and, in brackets, the lowest and highest of them (the spread
of the same setting), and the ratio to the run without pages *of the same round* (median
and range); the waits (per-frame means, median over the rounds); then the latency (median,
p99, over all pages and rounds), the images a page got (of the frames) and the drawings
per frame.
It prints the date and the load average before and after (the machine's cores may be
shared: say it with any number).
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

#: Frames left out at the start of every run (the tracker's first faces, the pages' first
#: image).
SKIP = 10


def client(url: str, seconds: float, out: Path) -> None:
    """A page: read the image stream (and, in a thread, the state events) until the server
    ends them or ``seconds`` pass; write the latency of each image, seconds, to ``out``
    (JSON)."""
    parts = urlsplit(url)
    host, port = parts.hostname or "127.0.0.1", int(parts.port or 80)
    stop = time.monotonic() + seconds
    events = 0

    def read_events() -> None:
        nonlocal events
        conn = http.client.HTTPConnection(host, port, timeout=5)
        conn.request("GET", "/events")
        response = conn.getresponse()
        try:
            while time.monotonic() < stop:
                line = response.readline()
                if not line:
                    break
                events += line.startswith(b"data:")
        except OSError:
            pass

    thread = threading.Thread(target=read_events, daemon=True)
    thread.start()
    conn = http.client.HTTPConnection(host, port, timeout=30)
    conn.request("GET", "/stream.mjpg")
    response = conn.getresponse()
    latencies: list[float] = []
    indices: list[int] = []
    try:
        while time.monotonic() < stop:
            headers: dict[str, str] = {}
            line = response.readline()
            if not line:
                break
            if not line.startswith(b"--"):
                continue
            while True:
                line = response.readline().strip()
                if not line:
                    break
                key, _, value = line.decode().partition(":")
                headers[key.strip().lower()] = value.strip()
            body = response.read(int(headers["content-length"]))
            received = time.time()
            if len(body) == int(headers["content-length"]):
                latencies.append(received - float(headers["x-frame-time"]))
                indices.append(int(headers["x-frame-index"]))
    except (OSError, KeyError, ValueError):
        pass
    thread.join(1.0)
    out.write_text(json.dumps({"latency": latencies, "indices": indices, "events": events}))


def _process_cpu(pid: int) -> float:
    """CPU seconds (user + system) of process ``pid`` so far (``nan`` without ``/proc``)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _sched() -> tuple[float, float]:
    """(on a core, waiting for a core), seconds, of the calling thread so far (Linux's
    ``/proc/thread-self/schedstat``; ``nan`` without it)."""
    try:
        fields = Path("/proc/thread-self/schedstat").read_text().split()
    except OSError:
        return float("nan"), float("nan")
    return int(fields[0]) / 1e9, int(fields[1]) / 1e9


def _drawing_cpu(view: Any) -> float:
    pid = view._drawer.pid
    return float("nan") if pid is None else _process_cpu(pid)


def run(pages: int, images: list[Any], video: Any, scene: Any, config: Any,
        work: Path) -> dict[str, Any]:
    """One paced run with ``pages`` client processes: per-frame costs (s) and the pages'
    results."""
    from withme.data.phases import PhaseFeed
    from withme.people.appearance import ShotCutDetector, default_appearance
    from withme.pipeline.online import OnlineCore
    from withme.pipeline.track import make_estimator, paced, run_frames
    from withme.synthetic.session import TWO_PERSON_PHASES
    from withme.web.liveapp import serve_live
    from withme.web.livestate import LiveView
    from withme.web.safety import ServeSettings

    core = OnlineCore(scene, config, estimator=make_estimator(None, video.camera, 4),
                      appearance=default_appearance(), cuts=ShotCutDetector(),
                      phases=PhaseFeed.from_intervals(list(TWO_PERSON_PHASES)))
    view = LiveView(scene, config, feed=None, phases_from="the video's script")
    server = serve_live(view, ServeSettings("127.0.0.1", 0), announce=None)
    seconds = len(images) / video.fps
    procs = []
    for k in range(pages):
        procs.append(subprocess.Popen([sys.executable, __file__, "--client", server.url,
                                       "--seconds", str(seconds + 30),
                                       "--out", str(work / f"page{pages}-{k}.json")]))
    deadline = time.monotonic() + 30
    while view.pages < pages and time.monotonic() < deadline:  # the pages connect
        time.sleep(0.05)
    time.sleep(0.5)
    released: dict[int, tuple[float, float, tuple[float, float]]] = {}
    wall: list[float] = []
    cpu: list[float] = []
    queued: list[float] = []  # waiting for a core
    blocked: list[float] = []  # neither on a core nor waiting for one
    sink: list[float] = []
    inner = view.write

    def timed_write(frame: Any) -> None:
        t0 = time.perf_counter()
        inner(frame)
        sink.append(time.perf_counter() - t0)

    view.write = timed_write  # type: ignore[method-assign]
    ends: dict[str, float] = {}
    close = view.close

    def measured_close() -> None:  # before the server's stop ends the drawing process
        ends.update(drawing=_drawing_cpu(view), encoded=view.encoded,
                    process=time.process_time(), thread=time.thread_time())
        close()

    view.close = measured_close  # type: ignore[method-assign]

    def source() -> Any:
        for k, t, image in paced(((k, k / video.fps, im) for k, im in enumerate(images))):
            released[k] = (time.perf_counter(), time.thread_time(), _sched())
            yield k, t, image

    def done(frame: Any) -> None:
        t_wall, t_cpu, (t_on, t_queued) = released[frame.index]
        on, waiting = _sched()
        wall.append(time.perf_counter() - t_wall)
        cpu.append(time.thread_time() - t_cpu)
        queued.append(waiting - t_queued)
        blocked.append(wall[-1] - (on - t_on) - queued[-1])

    process0, thread0, draw0 = time.process_time(), time.thread_time(), _drawing_cpu(view)
    encoded0 = view.encoded
    run_frames(source(), core, [view], on_frame=done)
    encoded = ends["encoded"] - encoded0
    draw = ends["drawing"] - draw0
    rest = (ends["process"] - process0) - (ends["thread"] - thread0)
    results = []
    for k, proc in enumerate(procs):
        proc.wait(timeout=seconds + 60)
        results.append(json.loads((work / f"page{pages}-{k}.json").read_text()))
    n = len(images)
    return {"wall": wall[SKIP:], "cpu": cpu[SKIP:], "sink": sink[SKIP:], "pages": results,
            "queued": queued[SKIP:], "blocked": blocked[SKIP:],
            "server": rest / n, "drawing": draw / n, "encoded": encoded / n}


def _ms(values: list[float]) -> str:
    """``median [low-high]`` of per-run values, milliseconds."""
    ms = [1000 * v for v in values]
    return f"{statistics.median(ms):.2f} [{min(ms):.2f}-{max(ms):.2f}]"


def _ratio(values: list[float]) -> str:
    return f"{statistics.median(values):.3f} [{min(values):.3f}-{max(values):.3f}]"


def _own(run: dict[str, Any]) -> list[float]:
    """Per frame: the wall time less the time spent waiting for a core (on a core, or
    waiting for other threads), seconds."""
    return [w - q for w, q in zip(run["wall"], run["queued"], strict=True)]


def table(counts: list[int], rounds: list[list[dict[str, Any]]], frames: int) -> str:
    """The Markdown table of the rounds (see the module docstring): a row per setting of
    ``counts``, in order; a setting given again gets its own row ("again"), its ratio to
    the first run without pages showing the measurement's own spread."""
    head = ("| pages | runs | CPU/frame | vs 0 pages | wall/frame | vs 0 pages "
            "| wall less waiting for a core | vs 0 pages | waiting for a core "
            "| waiting for other threads | sink write | server CPU/frame | drawing CPU/frame "
            "| encodings/frame | latency median | latency p99 | images/page |")
    lines = [head, "|" + " ---: |" * (head.count("|") - 1)]
    metrics = {"cpu": lambda r: r["cpu"], "wall": lambda r: r["wall"], "own": _own}
    base = counts.index(0) if 0 in counts else None
    for k, pages in enumerate(counts):
        runs = [r[k] for r in rounds]
        cells = []
        for metric in metrics.values():
            cells.append(_ms([statistics.median(metric(r)) for r in runs]) + " ms")
            cells.append(_ratio([statistics.median(metric(r[k]))
                                 / statistics.median(metric(r[base])) for r in rounds])
                         if base is not None else "-")
        for key in ("queued", "blocked"):  # means, that add up with the time on a core
            cells.append(f"{1000 * statistics.median(statistics.mean(r[key]) for r in runs):.2f}"
                         " ms")
        cells.append(f"{1000 * statistics.median(statistics.median(r['sink']) for r in runs):.3f}"
                     " ms")
        cells.append(f"{1000 * statistics.median(r['server'] for r in runs):.2f} ms")
        drawing = [r["drawing"] for r in runs if r["drawing"] == r["drawing"]]
        cells.append(f"{1000 * statistics.median(drawing):.2f} ms" if drawing else "-")
        cells.append(f"{statistics.median(r['encoded'] for r in runs):.2f}")
        lat = sorted(1000 * x for r in runs for p in r["pages"] for x in p["latency"])
        if lat:
            p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
            shown = statistics.median(len(p["indices"]) for r in runs for p in r["pages"])
            cells += [f"{statistics.median(lat):.1f} ms", f"{p99:.1f} ms",
                      f"{shown:.0f} of {frames}"]
        else:
            cells += ["-", "-", "-"]
        label = f"{pages} again" if pages in counts[:k] else str(pages)
        lines.append(f"| {label} | {len(runs)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=100, help="frames per run (10 per s)")
    parser.add_argument("--browsers", default="0,1,3,0",
                        help="numbers of pages, comma-separated, run in this order each round "
                        "(one given again: its own row, the measurement's own spread)")
    parser.add_argument("--repeat", type=int, default=5, help="rounds of the settings")
    parser.add_argument("--client", help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.client:
        client(args.client, args.seconds, args.out)
        return
    import tempfile

    from withme.io.scenefile import scene_from_toml
    from withme.synthetic.session import two_person_config, two_person_video

    video = two_person_video(fps=10.0)
    images = [im for _, _, im in video.frames()]
    while len(images) < args.frames:
        images += images[: args.frames - len(images)]
    images = images[: args.frames]
    scene = scene_from_toml(video.scene_toml, "two-person scene")
    config = two_person_config()
    counts = [int(c) for c in args.browsers.split(",")]
    load0 = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M %Z")
    rounds: list[list[dict[str, Any]]] = []
    with tempfile.TemporaryDirectory() as tmp:
        run(max(counts), images[: 2 * SKIP], video, scene, config, Path(tmp))  # warm-up
        for k in range(args.repeat):
            rounds.append([run(pages, images, video, scene, config, Path(tmp))
                           for pages in counts])
            print(f"round {k + 1} of {args.repeat} done", file=sys.stderr, flush=True)
    load1 = os.getloadavg()
    print(f"live view: {args.frames} frames of the two-person video at 10 frames/s per run, "
          f"{args.repeat} rounds of pages {','.join(map(str, counts))}, started {started}; "
          f"load average {' '.join(f'{x:.2f}' for x in load0)} before, "
          f"{' '.join(f'{x:.2f}' for x in load1)} after; {os.cpu_count()} cores")
    print(table(counts, rounds, args.frames))


if __name__ == "__main__":
    main()
