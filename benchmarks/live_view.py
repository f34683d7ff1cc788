"""The live view's cost: frame-to-page latency and the pipeline's per-frame cost with 0, 1
and 3 pages open.

Usage: python benchmarks/live_view.py [--frames N] [--browsers 0,1,3]

The generated two-person video (:func:`withme.synthetic.session.two_person_video`, 10 frames/s,
rendered once, in memory) is played at its own rate (:func:`withme.pipeline.track.paced`) through
the real pipeline (the default head-pose estimator, persons, attention, W) into a
:class:`~withme.web.livestate.LiveView` served on 127.0.0.1 (:func:`withme.web.liveapp.
serve_live`), once per number of pages. A page is a separate process (this script with
``--client``) that reads what the browser reads: the MJPEG image stream and the
server-sent state events, for as long as the run lasts. Per frame, the pipeline's cost is
the wall time from the frame's release by the source to the end of its sinks (pacing
sleeps excluded), and the CPU time of the pipeline's thread in that span (the work it did,
whatever else ran on the machine: on shared cores the wall time also holds the waits for
a core, which the pages' own processes lengthen); the latency is the time from the frame's
arrival in the sink to the image's last byte at the page (``X-Frame-Time`` to receipt, one
clock: one machine).

Prints a table: pages, frames, per-frame cost (wall median and mean, thread CPU median,
ms) and its ratios to the run without pages, latency (median, p99, ms), images received
per page (of the frames), and the load average (the machine's 2 cores are shared: say it
with any number). The TFLite networks' own threads are not in the thread CPU time.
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


def client(url: str, seconds: float, out: Path) -> None:
    """A page: read the image stream (and, in a thread, the state events) for ``seconds``;
    write the latency of each image, seconds, to ``out`` (JSON)."""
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
    conn = http.client.HTTPConnection(host, port, timeout=5)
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
    out.write_text(json.dumps({"latency": latencies, "indices": indices, "events": events}))


def run(pages: int, images: list[Any], video: Any, scene: Any, config: Any,
        work: Path) -> dict[str, Any]:
    """One paced run with ``pages`` client processes; costs (s) and the pages' results."""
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
                                       "--seconds", str(seconds + 3),
                                       "--out", str(work / f"page{pages}-{k}.json")]))
    time.sleep(1.5 if pages else 0.0)  # the pages connect
    released: dict[int, tuple[float, float]] = {}
    costs: list[float] = []
    cpu: list[float] = []

    def source() -> Any:
        for k, t, image in paced(((k, k / video.fps, im) for k, im in enumerate(images))):
            released[k] = (time.perf_counter(), time.thread_time())
            yield k, t, image

    def done(frame: Any) -> None:
        wall, thread = released[frame.index]
        costs.append(time.perf_counter() - wall)
        cpu.append(time.thread_time() - thread)

    run_frames(source(), core, [view], on_frame=done)
    results = []
    for k, proc in enumerate(procs):
        proc.wait(timeout=seconds + 30)
        results.append(json.loads((work / f"page{pages}-{k}.json").read_text()))
    return {"costs": costs, "cpu": cpu, "pages": results}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=160, help="frames per run (10 per s)")
    parser.add_argument("--browsers", default="0,1,3", help="numbers of pages, comma-separated")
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
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for pages in counts:
            load = os.getloadavg()[0]
            got = run(pages, images, video, scene, config, Path(tmp))
            rows.append((pages, got, load))
    base = statistics.median(rows[0][1]["costs"]) if rows and rows[0][0] == 0 else None
    print(f"live view: {args.frames} frames of the two-person video at 10 frames/s, "
          f"{time.strftime('%Y-%m-%d %H:%M %Z')}")
    base_cpu = statistics.median(rows[0][1]["cpu"]) if base else None
    print("pages  frames  cost median  cost mean  vs 0 pages  CPU median  vs 0 pages  "
          "latency median  latency p99  images/page  load")
    for pages, got, load in rows:
        costs = [1000 * c for c in got["costs"]]
        cpu = statistics.median(got["cpu"])
        cpu_ratio = f"{cpu / base_cpu:9.2f}" if base_cpu else "        -"
        lat = sorted(1000 * x for r in got["pages"] for x in r["latency"])
        med = statistics.median(costs)
        ratio = f"{med / (1000 * base):9.2f}" if base else "        -"
        if lat:
            p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))]
            latency = f"{statistics.median(lat):11.1f} ms  {p99:8.1f} ms"
        else:
            latency = f"{'-':>14}  {'-':>11}"
        shown = (statistics.mean(len(r["indices"]) for r in got["pages"])
                 if got["pages"] else float("nan"))
        print(f"{pages:5d}  {len(costs):6d}  {med:8.1f} ms  {statistics.mean(costs):6.1f} ms  "
              f"{ratio}   {1000 * cpu:6.1f} ms  {cpu_ratio}   {latency}  {shown:11.0f}  "
              f"{load:4.1f}")
    print(f"load average now: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
