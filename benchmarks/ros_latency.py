"""Rate and latency of ``withme ros``: images in at camera rate, results out, every image counted.

Usage (in the ROS venv, see ``make ros``):
    .venv-ros/bin/python benchmarks/ros_latency.py [--people 1|4] [--seconds 10] [--rate 30]
        [--node-cpu 1] [VIDEO]

Starts a ``rosmaster`` on a free loopback port and the node (``python -m withme ros``) as a
process of its own, pinned to ONE core (``--node-cpu``, default CPU 1) with one thread for
the numeric libraries; this process, on the other cores, publishes the video (640x360) as
``sensor_msgs/Image`` bgr8 with ``camera_info`` at ``--rate`` Hz on the wall clock (not
waiting for the node), and subscribes, as a separate node, to ``/withme/focus`` and
``/withme/withmeness``. ``--people 1``: the single-face clip; ``--people 4``: the Hamilton
clip (4-7 faces); both from the shared data. Reported:

* images sent, processed (an answer received here), not answered (sent minus processed:
  the drops seen from outside), and the node's own account (its last log line: replaced
  by a newer image, missing from the stamps, bad, left at the end); the two must agree;
* ``bus`` latency, from just before ``publish(image)`` to the image's LAST result message
  received here (all its persons' focus and W: serialisation, transport, decoding, pose,
  focus, W, publishing): median, p99, max;
* ``node`` latency: from the image's arrival in the node's callback to its last message
  published (the node's log);
* the node's CPU time per image sent (all its threads, from ``/proc``), which the
  machine's load inflates less than wall-clock latencies.

Target (the issue): four people at 30 Hz, no image unaccounted for, p99 under 100 ms, on
one core. The machine's load (``os.getloadavg``) is printed: latencies mean little on a
loaded machine. The last line is ``key=value`` pairs of the same numbers.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import socket  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import threading  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

PIN = os.environ.get("WITHME_BENCH_PIN", "1") == "1"
VIDEOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "videos"
CLIPS = {1: VIDEOS / "pyfeat_single_face.mp4",
         4: VIDEOS / "face_recognition_short_hamilton_clip.mp4"}


def _pct(ms: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(ms), q)) if ms else float("nan")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", nargs="?", help="default: the clip of --people")
    parser.add_argument("--people", type=int, choices=sorted(CLIPS), default=1)
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--rate", type=float, default=30.0)
    parser.add_argument("--node-cpu", type=int, default=1, help="the node's one core")
    args = parser.parse_args(argv)

    import rosgraph

    from withme.io.video import open_source

    video = args.video or str(CLIPS[args.people])
    frames = [img for _, _, img in open_source(video)]
    if frames[0].shape[:2] != (360, 640):
        import cv2

        frames = [cv2.resize(f, (640, 360)) for f in frames]
    n = int(args.seconds * args.rate)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    uri = f"http://127.0.0.1:{port}/"
    tmp = Path(tempfile.mkdtemp(prefix="withme-ros-latency-"))
    env = {**os.environ, "ROS_MASTER_URI": uri, "ROS_IP": "127.0.0.1",
           "ROS_HOME": str(tmp), "ROS_LOG_DIR": str(tmp / "log"), "PYTHONUNBUFFERED": "1"}
    os.environ.update({k: env[k] for k in ("ROS_MASTER_URI", "ROS_IP", "ROS_HOME",
                                           "ROS_LOG_DIR")})
    cpus = os.cpu_count() or 1
    node_cpu = args.node_cpu if args.node_cpu < cpus else 0
    procs: list[subprocess.Popen[bytes]] = []
    try:
        procs.append(subprocess.Popen(["rosmaster", "--core", "-p", str(port)], env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      start_new_session=True))
        while not rosgraph.is_master_online(uri):
            time.sleep(0.05)
        pin = (["taskset", "-c", str(node_cpu)] if Path("/usr/bin/taskset").exists() and PIN
               else [])
        node_out = (tmp / "node.out").open("wb")
        procs.append(subprocess.Popen(
            [*pin, sys.executable, "-m", "withme", "ros", "--scene", "hri2016"], env=env,
            stdout=node_out, stderr=subprocess.STDOUT, start_new_session=True))
        bus, cpu_s = drive(frames, n, args.rate, procs[1].pid, node_cpu)
        os.killpg(procs[1].pid, signal.SIGINT)
        procs[1].wait(30)
        log = (tmp / "node.out").read_text(errors="replace")
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(10)
    m = re.search(r"(\d+) images processed of (\d+) received; (\d+) dropped \((\d+) replaced "
                  r"by a newer one, (\d+) missing from the stamps, (\d+) bad, (\d+) out of "
                  r"order, (\d+) left at the end\)(?:; from arrival to publication \(after "
                  r"the first \d+\): median ([\d.]+) ms, p99 ([\d.]+) ms)?", log)
    if m is None:
        print(log[-3000:], file=sys.stderr)
        print("error: the node did not log its counts", file=sys.stderr)
        return 1
    processed, received, dropped, replaced, missing, bad, order, left = (
        int(v) for v in m.groups()[:8])
    node_med, node_p99 = (float(m.group(9)), float(m.group(10))) if m.group(9) else (
        float("nan"), float("nan"))
    load = os.getloadavg()
    answered = len(bus)
    print(f"load average (1, 5, 15 min): {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; "
          f"cores: {cpus}; the node pinned to CPU {node_cpu} (not reserved: shared with the "
          "machine's other work)")
    print(f"{Path(video).name}: {n} images at {args.rate:g} Hz, 640x360 bgr8 "
          f"(--people {args.people})")
    print(f"seen from the subscriber: {answered} images answered, {n - answered} not "
          f"(sent {n} + 30 warm-up)")
    print(f"the node's account: {received} received, {processed} processed, {dropped} "
          f"dropped = {replaced} replaced by a newer image + {missing} missing from the "
          f"stamps + {bad} bad + {order} out of order + {left} left at the end")
    unaccounted = (n + 30) - (processed + dropped)
    print(f"images unaccounted for: {unaccounted}")
    print(f"{'latency (ms)':34s} {'median':>8s} {'p99':>8s} {'max':>8s}")
    print(f"{'bus: publish -> last result recv':34s} {_pct(bus, 50):8.2f} {_pct(bus, 99):8.2f} "
          f"{max(bus) if bus else float('nan'):8.2f}")
    print(f"{'node: arrival -> published':34s} {node_med:8.2f} {node_p99:8.2f}")
    print(f"node CPU time per image sent (all its threads): {1000 * cpu_s / n:.2f} ms")
    print(f"people={args.people} sent={n} answered={answered} not_answered={n - answered} "
          f"node_processed={processed} node_dropped={dropped} replaced={replaced} "
          f"missing={missing} unaccounted={unaccounted} bus_median_ms={_pct(bus, 50):.2f} "
          f"bus_p99_ms={_pct(bus, 99):.2f} node_median_ms={node_med:.2f} "
          f"node_p99_ms={node_p99:.2f} node_cpu_ms_per_image={1000 * cpu_s / n:.2f} "
          f"load1={load[0]:.2f}")
    return 0


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process (all its threads), seconds (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def drive(frames: list[np.ndarray], n: int, rate: float, node_pid: int, node_cpu: int
          ) -> tuple[list[float], float]:
    """Publish ``n`` frames at ``rate`` Hz (after 30 warm-up frames); milliseconds from
    publish to the last result message of each image answered, and the node's CPU seconds
    over those ``n`` frames."""
    import rospy

    from withme.geometry.camera import CameraIntrinsics
    from withme.ros.messages import message_class
    from withme.ros.player import CameraPublisher

    others = set(range(os.cpu_count() or 1)) - {node_cpu}
    if hasattr(os, "sched_setaffinity") and others:
        os.sched_setaffinity(0, others)
    rospy.init_node("withme_latency", disable_signals=True)
    sent: dict[int, float] = {}
    last: dict[int, float] = {}
    lock = threading.Lock()

    def on_result(msg: object) -> None:
        now = time.perf_counter()
        stamp = msg.header.stamp.to_nsec()  # type: ignore[attr-defined]
        with lock:
            last[stamp] = now

    subs = [rospy.Subscriber(topic, message_class(kind), on_result, queue_size=1000)
            for topic, kind in (("/withme/focus", "withme_msgs/Focus"),
                                ("/withme/withmeness", "withme_msgs/WithMeness"))]
    cam = CameraPublisher(camera=CameraIntrinsics.from_image_size(640, 360), queue_size=1)
    cam.wait_for_subscribers(60)
    while any(sub.get_num_connections() == 0 for sub in subs):
        time.sleep(0.05)
    # warm-up: the node loads its models on the first frames
    base = 1_700_000_000_000_000_000
    period = 1.0 / rate
    for i in range(30):
        cam.publish(frames[i % len(frames)], base + round(i * 1e9 / rate))
        time.sleep(0.2)
    cpu0 = cpu_seconds(node_pid)
    start = time.perf_counter()
    for i in range(n):
        stamp = base + round((30 + i) * 1e9 / rate)
        target = start + i * period
        wait = target - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        sent[stamp] = time.perf_counter()
        cam.publish(frames[(30 + i) % len(frames)], stamp)
    time.sleep(2.0)
    cpu = cpu_seconds(node_pid) - cpu0
    rospy.signal_shutdown("done")
    with lock:
        return [1000 * (last[s] - t) for s, t in sent.items() if s in last], cpu


if __name__ == "__main__":
    sys.exit(main())
