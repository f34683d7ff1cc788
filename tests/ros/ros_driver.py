"""The other side of the ROS tests: a camera, a TF tree and phases; real subscribers.

Run by tests/ros/test_ros_node.py as a separate ROS node (``python ros_driver.py PLAN.json
OUT.jsonl``). It publishes the frames of the shared clip (the study of rosfixtures) one at a
time and, in lockstep, waits for the node's ``/withme/withmeness`` of that image's stamp
before the next one, so that no frame is dropped and the results can be compared with
``withme track`` on the same frames. Every message it receives is written to OUT.jsonl.

Plan keys: ``clip``; ``video``: ``{"fps": F}`` for the generated two-person video at F
frames per second instead of the clip (:func:`withme.synthetic.session.two_person_video`);
``frames`` (how many of the clip); ``topic``; ``compressed``;
``encoding``; ``camera_info_from`` (the first frame index with camera_info);
``phases`` (lines published before the first frame); ``camera`` (fx, fy, cx, cy of the
camera_info published; default: withme's uncalibrated default) and ``size`` (its width and
height; default 640x360); ``ns``: the node's namespace (its topics are subscribed there);
``graph``: after each frame of the clip, record the node's per-person and per-face topics
on the master; ``extra``: a list of steps after the clip:

- ``{"encoding": E, "count": N, "gap": S}``: N more frames, S seconds apart (not waited
  for with ``"wait": false``);
- ``{"pause": S}``;
- ``{"bad": N, "kind": K}``: N images withme cannot read, K ``encoding`` (16UC1, the
  default), ``empty`` (0x0) or ``step`` (rows too short);
- ``{"bad_info": "zero"|"nan", "count": N}``: bad camera_info;
- ``{"replay": N}``: the clip's first N frames again with their stamps (a bag played twice);
- ``{"burst": N, "rate": HZ}``: N frames sent at HZ, stamped at 30 Hz (a bag played
  faster), not waited for; ``"skip_every": K`` leaves every K-th out after the first 3 K;
- ``{"blank": N}``: N black frames, 0.1 s apart, not waited for.

Every ``/diagnostics`` status and ``/cropped`` image is recorded too, and REP-155's persons:
``/humans/persons/tracked`` and ``known``, and each person's latched ``face_id`` and
``anonymous`` (subscribed to when the person is first tracked).
"""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: rosfixtures

from rosfixtures import (
    OPTICAL,
    T_LINK_OPTICAL,
    T_WORLD_LINK,
    clip_frames,
    frame_time,
    stamp_ns,
    toy_world,
)


def main() -> int:
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    from withme.io.rosmsg import Message, transform_fields
    from withme.ros.messages import message_class, to_ros
    from withme.ros.player import CameraPublisher

    plan = json.loads(Path(sys.argv[1]).read_text())
    out = Path(sys.argv[2]).open("w", encoding="utf-8")
    lock = threading.Lock()
    seen_w: dict[int, int] = {}
    cond = threading.Condition(lock)

    def record(kind: str, data: dict[str, Any]) -> None:
        with cond:
            out.write(json.dumps({"kind": kind, "at": time.perf_counter(), **data}) + "\n")
            out.flush()
            if kind == "withmeness":
                seen_w[data["stamp"]] = seen_w.get(data["stamp"], 0) + 1
                cond.notify_all()

    def stamp(msg: Any) -> int:
        return int(msg.header.stamp.to_nsec())

    rospy.init_node("withme_test_driver", disable_signals=True)
    ns = plan.get("ns", "")  # the node's namespace
    cropped: dict[str, Any] = {}  # face id -> its /cropped subscriber
    person_subs: dict[str, list[Any]] = {}  # person key -> its face_id, anonymous subscribers

    def on_persons(m: Any) -> None:
        from std_msgs.msg import Bool

        record("persons", {"stamp": stamp(m), "ids": list(m.ids)})
        for key in m.ids:
            if key not in person_subs:
                base = f"{ns}/humans/persons/{key}"
                person_subs[key] = [
                    rospy.Subscriber(f"{base}/face_id", String, lambda f, key=key: record(
                        "face_id", {"person": key, "face": f.data})),
                    rospy.Subscriber(f"{base}/anonymous", Bool, lambda a, key=key: record(
                        "anonymous", {"person": key, "data": a.data}))]

    def on_tracked(m: Any) -> None:
        from sensor_msgs.msg import Image

        record("tracked", {"stamp": stamp(m), "ids": list(m.ids)})
        for pid in m.ids:
            if pid not in cropped:
                cropped[pid] = rospy.Subscriber(
                    f"{ns}/humans/faces/{pid}/cropped", Image, lambda c, pid=pid: record(
                        "cropped", {"stamp": stamp(c), "person": pid, "width": c.width,
                                    "height": c.height, "encoding": c.encoding}))

    subs = [
        rospy.Subscriber(f"{ns}/withme/focus", message_class("withme_msgs/Focus"), lambda m: record(
            "focus", {"stamp": stamp(m), "person": m.person, "known": m.known,
                      "targets": list(m.targets), "frame_id": m.header.frame_id})),
        rospy.Subscriber(f"{ns}/withme/withmeness", message_class("withme_msgs/WithMeness"),
                         lambda m: record("withmeness", {
                             "stamp": stamp(m), "person": m.person, "phase": m.phase,
                             "w": None if m.w != m.w else m.w, "window": m.window})),
        rospy.Subscriber(f"{ns}/humans/faces/tracked", message_class("hri_msgs/IdsList"),
                         on_tracked),
        rospy.Subscriber(f"{ns}/humans/persons/tracked", message_class("hri_msgs/IdsList"),
                         on_persons),
        rospy.Subscriber(f"{ns}/humans/persons/known", message_class("hri_msgs/IdsList"),
                         lambda m: record("known", {"stamp": stamp(m), "ids": list(m.ids)})),
        rospy.Subscriber("/tf", TFMessage, lambda m: [record("tf", {
            "stamp": int(t.header.stamp.to_nsec()), "parent": t.header.frame_id,
            "child": t.child_frame_id, "xyz": [t.transform.translation.x,
                                               t.transform.translation.y,
                                               t.transform.translation.z]})
            for t in m.transforms
            if t.child_frame_id.startswith(("face_", "gaze_"))]),
        rospy.Subscriber(f"{ns}/withme/description", String,
                         lambda m: record("description", {"data": m.data})),
        rospy.Subscriber("/diagnostics", DiagnosticArray, lambda m: [record("diagnostics", {
            "name": st.name, "level": int(st.level), "message": st.message,
            "values": {kv.key: kv.value for kv in st.values}}) for st in m.status]),
    ]
    compressed = plan.get("compressed")  # None, "png" or "jpeg"
    intrinsics = None
    if plan.get("camera"):  # fx, fy, cx, cy of the camera_info published
        from withme.geometry.camera import CameraIntrinsics

        fx, fy, cx, cy = plan["camera"]
        width, height = plan.get("size", (640, 360))
        intrinsics = CameraIntrinsics(fx, fy, cx, cy, width=width, height=height)
    camera = CameraPublisher(plan.get("topic", "/camera/image_raw"),
                             encoding=plan.get("encoding", "bgr8"), frame_id=OPTICAL,
                             compressed=compressed, camera=intrinsics,
                             phase_topic=f"{ns}/withme/phase")
    static = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
    if plan.get("video"):  # the generated two-person video
        from withme.synthetic.session import two_person_video

        video = two_person_video(fps=float(plan["video"]["fps"]))
        frames = [image for _, _, image in video.frames()][: int(plan.get("frames", video.n))]
    else:
        frames = clip_frames(Path(plan["clip"]))[: int(plan.get("frames", 72))]
    n = len(frames)
    if not camera.wait_for_subscribers(30.0):
        print("driver: the node did not subscribe", file=sys.stderr)
        return 3
    # the node subscribes to our topics and we to its: wait for both directions
    end = time.monotonic() + 30
    while time.monotonic() < end and any(s.get_num_connections() == 0 for s in subs[:5]):
        time.sleep(0.05)
    static.publish(to_ros(Message("/tf_static", "tf2_msgs/TFMessage", stamp_ns(0), {
        "transforms": [transform_fields(stamp_ns(0), "world", "camera_link", T_WORLD_LINK),
                       transform_fields(stamp_ns(0), "camera_link", OPTICAL, T_LINK_OPTICAL)]
    })))
    for i in range(n + 200):  # the toy's TF for the whole run, ahead of the images
        camera.publish_tf("world", "toy", toy_world(frame_time(min(i, n - 1))), stamp_ns(i))
    for line in plan.get("phases", []):
        camera.publish_phase(line)
    time.sleep(0.5)

    def send(index: int, image: Any, wait: bool, encoding: str | None = None,
             info: bool = True) -> bool:
        ns = stamp_ns(index)
        with cond:
            before = seen_w.get(ns, 0)
        if encoding is not None:
            camera.encoding = encoding
        if info:
            camera.publish(image, ns)
        else:  # the image alone
            camera.image_pub.publish(camera.image_message(image, ns))
        if not wait:
            return True
        with cond:  # a bag played again sends the same stamps: one more W of it
            return cond.wait_for(lambda: seen_w.get(ns, 0) > before, timeout=20.0)

    import rosgraph

    master = rosgraph.Master("/withme_test_driver")
    info_from = int(plan.get("camera_info_from", 0))
    for i, image in enumerate(frames):
        if not send(i, image, True, info=i >= info_from):
            print(f"driver: no W for frame {i}", file=sys.stderr)
            return 4
        if plan.get("graph"):  # the node's per-person and per-face topics now
            published = [t for t, _ in master.getSystemState()[0]]
            record("graph", {"stamp": stamp_ns(i), "topics": sorted(
                t for t in published if t.startswith((f"{ns}/humans/persons/",
                                                      f"{ns}/humans/faces/")))})
    index = n
    for step in plan.get("extra", []):
        if "replay" in step:  # the clip's first N frames again, with their stamps: a bag
            for i in range(int(step["replay"])):  # played a second time
                ok = send(i, frames[i % n], True)
                record("sent", {"stamp": stamp_ns(i), "encoding": "bgr8", "answered": ok})
            continue
        if "burst" in step:  # N frames at RATE Hz on the wall clock, not waited for
            start = time.perf_counter()
            skip = int(step.get("skip_every", 0))  # leave every SKIP-th out (a lossy link)
            for k in range(int(step["burst"])):
                delay = start + k / float(step["rate"]) - time.perf_counter()
                if delay > 0:
                    time.sleep(delay)
                if not (skip and k >= 3 * skip and k % skip == skip - 1):
                    ns = stamp_ns(index + k)  # stamped at the camera's 30 Hz
                    camera.publish(frames[k % n], ns)
                    record("sent", {"stamp": ns, "encoding": "bgr8"})
            index += int(step["burst"])
            time.sleep(float(step.get("after", 1.0)))
            continue
        if "pause" in step:
            time.sleep(float(step["pause"]))
            continue
        if "blank" in step:  # N black frames (nobody in view), 0.1 s apart, not waited for
            import numpy as np

            for _ in range(int(step["blank"])):
                send(index, np.zeros_like(frames[0]), False)
                record("sent", {"stamp": stamp_ns(index), "encoding": "blank"})
                index += 1
                time.sleep(0.1)
            continue
        if "bad" in step:  # images in an encoding withme does not read
            from sensor_msgs.msg import Image

            from withme.io.rosmsg import header
            from withme.ros.messages import build

            kind = step.get("kind", "encoding")  # encoding, empty (0x0), step (too short)
            fields = {"encoding": {"height": 2, "width": 2, "encoding": "16UC1", "step": 4,
                                   "data": bytes(8)},
                      "empty": {"height": 0, "width": 0, "encoding": "bgr8", "step": 0,
                                "data": b""},
                      "step": {"height": 2, "width": 4, "encoding": "bgr8", "step": 6,
                               "data": bytes(12)}}[kind]
            for _ in range(int(step["bad"])):
                camera.image_pub.publish(build(Image, {
                    "header": header(stamp_ns(index), OPTICAL), **fields}))
                record("sent", {"stamp": stamp_ns(index), "encoding": fields["encoding"]})
                index += 1
                time.sleep(float(step.get("gap", 0.0)))
            continue
        if "bad_info" in step:  # camera_info with K all zeros ("zero") or a NaN focal length
            from sensor_msgs.msg import CameraInfo

            from withme.io.rosmsg import header
            from withme.ros.messages import build

            fx = float("nan") if step["bad_info"] == "nan" else 0.0
            k = [fx, 0.0, 320.0, 0.0, fx, 180.0, 0.0, 0.0, 1.0] if fx != 0.0 else [0.0] * 9
            for _ in range(int(step.get("count", 1))):
                camera.info_pub.publish(build(CameraInfo, {
                    "header": header(stamp_ns(index), OPTICAL), "height": 360, "width": 640,
                    "distortion_model": "plumb_bob", "D": [0.0] * 5, "K": k}))
                time.sleep(0.05)
            continue
        for k in range(int(step.get("count", 1))):
            ok = send(index, frames[k % n], bool(step.get("wait", True)),
                      encoding=step.get("encoding", "bgr8"))
            record("sent", {"stamp": stamp_ns(index), "encoding": step.get("encoding"),
                            "answered": ok})
            index += 1
            time.sleep(float(step.get("gap", 0.0)))
    time.sleep(0.3)
    out.close()
    rospy.signal_shutdown("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
