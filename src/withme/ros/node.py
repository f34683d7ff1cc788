"""The ROS 1 node of ``withme ros``: camera images in, faces, focus and with-me-ness out.

:class:`WithmeNode` subscribes to an image topic (``sensor_msgs/Image`` in the encodings of
:mod:`withme.io.rosimage`, or ``sensor_msgs/CompressedImage``: the type is taken from the
publisher's connection), its ``camera_info`` and a phase topic (``std_msgs/String``, the lines
of ``withme track --phases -``: ``phase NAME``, ``phase``, or JSON), runs the online core on
each image and publishes the messages of :func:`withme.io.rosmsg.frame_messages` (TF
``face_<id>``/``gaze_<id>``, ``/humans/faces/tracked``, ``/humans/faces/<id>/roi``,
``/humans/persons/tracked`` and ``known``, ``/withme/focus``, ``/withme/withmeness``), the
latched ``/humans/persons/<key>/face_id`` and ``anonymous`` of each person in view
(:class:`withme.io.rosmsg.PersonLinks`: ``<key>`` is the person's key of the session
folder's tables, ``person_<n>``), plus the latched ``/withme/description``. It is
one more output of the core: any other frame sink (e.g. the session folder) gets the same
frames.

Camera rate: the subscriber's callback only puts the image in a one-image slot (the latest
image) and a worker thread takes it from there through the core, so that the node always
works on the newest image and an image that waited while the core was busy is replaced by
a newer one, by design. Between images the worker describes the re-identification's
pending face samples ahead of need (the same ids), so that a frame where faces appear
does not describe them all at once. Every image not processed is counted
(:class:`ImageCounts`): those replaced in the slot, those that never reached the callback
(from the gaps between the stamps, against the camera's period), those that could not be
decoded, those out of order.
Once a second the node publishes a ``diagnostic_msgs/DiagnosticArray`` on ``/diagnostics``
with the rates, these counts and the latency from arrival to publication.

Time: the core's ``t`` is the image's stamp in seconds since a time origin (the first
image's stamp), so that the logs read like those of ``withme track`` on the same frames.
When time goes backwards (a bag played again, a bag loop, simulated time reset) the node
says so in one line, takes a new origin so that ``t`` goes on one camera period after the
last image's, clears its TF buffer, and keeps processing; an image with the stamp of the
image before is dropped (counted). Scene targets that name a TF frame are looked up in
tf2's buffer at the image's stamp, from the image's ``frame_id`` (its optical frame), held
up to ``tf_tolerance`` seconds (:class:`withme.geometry.tf.TfTargets`).

Robustness: an image that cannot be decoded (an unsupported encoding...) is dropped with one
error per kind of problem, not one per frame; images before any ``camera_info`` use the
60-degree default (one warning), and the first ``camera_info`` switches to it. A watchdog
checks the master every second: when it goes away the node says so once and keeps
publishing on the connections it has (ROS 1 topics are peer to peer); when it comes back the
node registers its topics again, so that new subscribers find it. Nothing is published or
logged through rospy once rospy is shut down (a later log line goes to stderr): rospy would
otherwise fail on closed topics or register the node's name again.
"""

from __future__ import annotations

import random
import re
import struct
import sys
import threading
import time
import warnings
import xmlrpc.client
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from withme.errors import WithmeError, WithmeWarning
from withme.geometry.tf import DEFAULT_TOLERANCE, TfTargets
from withme.geometry.transforms import Transform
from withme.io.rosmsg import (
    FOCUS_TOPIC,
    KNOWN_TOPIC,
    PERSONS_TOPIC,
    TF_TOPIC,
    TRACKED_TOPIC,
    WITHMENESS_TOPIC,
    Message,
    PersonLinks,
    description_message,
    frame_messages,
    header,
    person_topics,
    roi_topic,
)

#: Images whose latency is not counted: the models load and warm up on the first ones.
WARMUP_IMAGES = 30
#: Seconds between two ``/diagnostics`` statuses.
DIAGNOSTICS_PERIOD = 1.0
#: The latency (s, arrival to publication) above which the status is a warning.
LATENCY_BOUND = 0.1
#: Topics kept absolute (global by convention); the others are relative to the node's
#: namespace, so that ``__ns:=`` and remappings apply.
GLOBAL_TOPICS = (TF_TOPIC, "/tf_static", "/diagnostics")
#: Letters of the face ids (REP-155: short random ids, unique across nodes).
ID_LETTERS = "abcdefghijklmnopqrstuvwxyz"


def bus_name(topic: str) -> str:
    """The name the node uses for one of withme's topics: relative (``withme/focus``,
    resolved in the node's namespace), except :data:`GLOBAL_TOPICS`."""
    return topic if topic in GLOBAL_TOPICS else topic.lstrip("/")


def cropped_topic(person: str) -> str:
    """REP-155's ``/humans/faces/<id>/cropped``: the face's crop (``sensor_msgs/Image``)."""
    return f"/humans/faces/{person}/cropped"


def log(level: str, message: str) -> None:
    """``rospy.log<level>`` (``info``, ``warn``, ``err``) while rospy runs; after its
    shutdown, a line on stderr (rospy's logging would register the node's name again)."""
    import rospy.core

    if rospy.core.is_shutdown_requested() or rospy.core.is_shutdown():
        print(f"[{level.upper()}] {message}", file=sys.stderr, flush=True)
    else:
        getattr(rospy, "log" + level)("%s", message)


def problem_kind(exc: BaseException) -> str:
    """The kind of a problem, for reporting each kind once: its message with the numbers
    left out (a 0x0 image and a row too short are two kinds; two sizes of 0x0 one)."""
    return re.sub(r"[-+]?\d[\d.e+-]*|\b(?:nan|inf)\b", "#", str(exc))


def header_stamp(buff: bytes) -> int | None:
    """The stamp (ns) of a serialised ROS 1 message that begins with a ``std_msgs/Header``
    (``sensor_msgs/Image``, ``CompressedImage``: seq, sec, nsec as little-endian uint32);
    None when too short."""
    if len(buff) < 12:
        return None
    _, sec, nsec = struct.unpack_from("<3I", buff)
    return sec * 1_000_000_000 + nsec


@dataclass
class ImageCounts:
    """Every image seen or missed by the node (counts since the start).

    ``received``: callbacks; ``processed``: through the core and published; ``replaced``:
    waited in the slot and were replaced by a newer image (stale, dropped by design);
    ``missing``: never reached the callback, from the gaps between consecutive stamps
    (a gap of k camera periods is k - 1 images); ``bad``: could not be decoded or the core
    refused them; ``out_of_order``: the stamp of the image before (a duplicate); ``left``:
    still in the slot when the node closed.
    ``period``: the camera's period (s, the median of the last stamp gaps; None until
    known)."""

    received: int = 0
    processed: int = 0
    replaced: int = 0
    missing: int = 0
    bad: int = 0
    out_of_order: int = 0
    left: int = 0
    period: float | None = None
    _gaps: deque[int] = field(default_factory=lambda: deque(maxlen=31))
    _last: int | None = None

    @property
    def dropped(self) -> int:
        """Images of the camera not processed (every kind)."""
        return self.replaced + self.missing + self.bad + self.out_of_order + self.left

    def arrived(self, stamp: int | None) -> None:
        """An image stamped ``stamp`` (ns) reached the callback: counts the images missing
        before it (a gap over 1.5 periods, once the period is known from 10 gaps)."""
        self.received += 1
        if stamp is None:
            return
        last, self._last = self._last, stamp
        if last is None or stamp <= last:  # the first, or time went back: a new sequence
            return
        gap = stamp - last
        if len(self._gaps) >= 10:
            period = sorted(self._gaps)[len(self._gaps) // 2]
            self.period = period / 1e9
            if gap > 1.5 * period:
                self.missing += round(gap / period) - 1
                return  # a gap of missing images does not change the period
        self._gaps.append(gap)


def route_warnings_to_rospy() -> None:
    """Show :class:`~withme.errors.WithmeWarning` through ``rospy.logwarn`` (once each)."""
    previous = warnings.showwarning

    def show(message: Any, category: Any, filename: str, lineno: int, file: Any = None,
             line: Any = None) -> None:
        if issubclass(category, WithmeWarning):
            log("warn", f"withme: {message}")
        else:
            previous(message, category, filename, lineno, file, line)

    warnings.showwarning = show


class _Once:
    """Report each kind of problem once (and count the repeats)."""

    def __init__(self, log: Callable[[str], None]) -> None:
        self.log = log  # e.g. lambda m: log("warn", m)
        self.counts: dict[str, int] = {}

    def __call__(self, key: str, message: str) -> None:
        n = self.counts.get(key, 0)
        self.counts[key] = n + 1
        if n == 0:
            self.log(message + " (reported once; later ones are counted)")


class WithmeNode:
    """The node (see the module docstring).

    ``core``: the online core (``process(image, t, index, camera=...)`` -> frame with
    ``persons``; ``scene``, ``config``, ``estimator``, ``set_phase``); ``sinks``: other frame
    sinks (``write``, ``close``) fed with the same frames; ``tf_frames``: scene target -> TF
    frame; ``settings``: what the description reports.
    """

    def __init__(
        self,
        core: Any,
        *,
        image_topic: str = "camera/image_raw",
        camera_info_topic: str | None = None,
        phase_topic: str = "withme/phase",
        tf_frames: dict[str, str] | None = None,
        tf_tolerance: float = DEFAULT_TOLERANCE,
        sinks: Sequence[Any] = (),
        settings: dict[str, Any] | None = None,
        queue_size: int = 1,
        watchdog_period: float = 1.0,
    ) -> None:
        import rospy
        import tf2_ros
        from std_msgs.msg import String

        from withme.ros.messages import message_class

        self.core = core
        self.sinks = list(sinks)
        self.image_topic = rospy.resolve_name(image_topic)
        if camera_info_topic is None:
            base = self.image_topic
            base = base[: -len("/compressed")] if base.endswith("/compressed") else base
            camera_info_topic = base.rsplit("/", 1)[0] + "/camera_info"
        self.camera_info_topic = rospy.resolve_name(camera_info_topic)
        self.phase_topic = rospy.resolve_name(phase_topic)
        self.window = float(getattr(core, "window", core.config.window))
        self.error_once = _Once(lambda m: log("err", m))
        self.warn_once = _Once(lambda m: log("warn", m))
        self.frames = 0
        self.counts = ImageCounts()
        #: seconds from each image's arrival (the callback) to its last message published,
        #: after the first :data:`WARMUP_IMAGES` (logged at :meth:`close`)
        self.latencies: deque[float] = deque(maxlen=100_000)
        self.time_origins = 0  # times time went backwards: a new origin each
        self._origin: int | None = None
        self._last_stamp = -1
        self._last_t = 0.0
        self._ids: dict[int, str] = {}  # the core's person -> the published face id
        self._rng = random.SystemRandom()
        self._in_view: set[str] = set()  # face ids with per-face topics advertised
        self.person_links = PersonLinks()  # the persons in view, with per-person topics
        self._slot: tuple[Any, float] | None = None  # the latest image and its arrival
        self._slot_cond = threading.Condition()
        self._recent: deque[tuple[float, float]] = deque()  # (done at, latency) for status
        self._camera_seen = False
        self._camera_key: tuple[Any, ...] | None = None
        self._lock = threading.Lock()  # one image at a time through the core
        self._closed = False
        self._publishers: dict[str, Any] = {}
        self._registered: list[tuple[str, str, str]] = []  # (topic, type, "pub"|"sub")
        self._pending: set[str] = set()
        self.master_online = True
        self.tf_buffer = tf2_ros.Buffer(cache_time=rospy.Duration(30))
        self.tf_listener = tf2_ros.TransformListener(self.tf_buffer)
        self._registered += [("/tf", "tf2_msgs/TFMessage", "sub"),
                             ("/tf_static", "tf2_msgs/TFMessage", "sub")]
        self.tf_targets = (TfTargets(core.scene, tf_frames, self._lookup)
                           if tf_frames else None)
        self.tf_tolerance = float(tf_tolerance)
        message_class("hri_msgs/NormalizedRegionOfInterest2D")  # generated before any image
        for topic, msgtype in ((TF_TOPIC, "tf2_msgs/TFMessage"),
                               (TRACKED_TOPIC, "hri_msgs/IdsList"),
                               (PERSONS_TOPIC, "hri_msgs/IdsList"),
                               (KNOWN_TOPIC, "hri_msgs/IdsList"),
                               (FOCUS_TOPIC, "withme_msgs/Focus"),
                               (WITHMENESS_TOPIC, "withme_msgs/WithMeness")):
            # advertised now, so that subscribers are connected before the first image
            self._advertise(Message(topic, msgtype, 0, {}))
        stamp = rospy.Time.now()
        description = description_message(stamp.to_nsec(), core.scene, core.config,
                                          settings or {}, tf_frames or {})
        self._publish(description)
        self._subs = [
            rospy.Subscriber(self.image_topic, rospy.AnyMsg, self._on_image,
                             queue_size=queue_size, buff_size=2**24),
            rospy.Subscriber(self.camera_info_topic, message_class("sensor_msgs/CameraInfo"),
                             self._on_camera_info, queue_size=1),
            rospy.Subscriber(self.phase_topic, String, self._on_phase, queue_size=100),
        ]
        self._registered += [(self.image_topic, "*", "sub"),
                             (self.camera_info_topic, "sensor_msgs/CameraInfo", "sub"),
                             (self.phase_topic, "std_msgs/String", "sub")]
        self._watchdog = threading.Thread(target=self._watch_master, args=(watchdog_period,),
                                          name="withme-master-watchdog", daemon=True)
        self._watchdog.start()
        from diagnostic_msgs.msg import DiagnosticArray

        self._diagnostics = rospy.Publisher(bus_name("/diagnostics"), DiagnosticArray,
                                            queue_size=10)
        self._registered.append(("/diagnostics", "diagnostic_msgs/DiagnosticArray", "pub"))
        self._worker = threading.Thread(target=self._work, name="withme-core", daemon=True)
        self._worker.start()
        self._status = threading.Thread(target=self._report, args=(DIAGNOSTICS_PERIOD,),
                                        name="withme-diagnostics", daemon=True)
        self._status.start()
        log("info", f"withme: {self.image_topic} -> faces, focus and with-me-ness (scene "
            f"{core.scene.name}, config {core.config.name})")

    # -- inputs ----------------------------------------------------------------------------
    def _on_camera_info(self, msg: Any) -> None:
        from withme.io.rosimage import camera_from_info

        try:
            camera = camera_from_info(msg.K, msg.D, msg.width, msg.height)
        except WithmeError as exc:
            self.warn_once(f"camera_info:{problem_kind(exc)}",
                           f"withme: {self.camera_info_topic}: {exc}; keeping the previous "
                           "intrinsics")
            return
        key = (camera.fx, camera.fy, camera.cx, camera.cy, camera.width, camera.height,
               tuple(camera.dist))
        estimator = getattr(self.core, "estimator", None)
        with self._lock:  # not while an image is in the core
            if estimator is not None and key != self._camera_key:
                estimator.camera = camera  # the estimators take a new camera between frames
                self._camera_key = key
            self._camera_seen = True

    def _on_phase(self, msg: Any) -> None:
        from withme.io.phasestream import parse_phase_line

        try:
            event = parse_phase_line(msg.data)
        except WithmeError as exc:
            self.warn_once(f"phase:{exc}", f"withme: {self.phase_topic}: ignored: {exc}")
            return
        if event is not None:  # a JSON "t" is the core's time (s since the first image)
            when, phase = event
            self.core.set_phase(when, phase)

    def _decode(self, msg: Any) -> tuple[Any, Any] | None:
        from sensor_msgs.msg import CompressedImage, Image

        from withme.io.rosimage import compressed_to_bgr, image_to_bgr

        kind = msg._connection_header.get("type", "")
        try:
            if kind == "sensor_msgs/Image":
                img = Image().deserialize(msg._buff)
                return img.header, image_to_bgr(img.encoding, img.width, img.height, img.step,
                                                img.data)
            if kind == "sensor_msgs/CompressedImage":
                img = CompressedImage().deserialize(msg._buff)
                return img.header, compressed_to_bgr(img.format, img.data)
            raise WithmeError(f"expected sensor_msgs/Image or CompressedImage, got {kind!r}")
        except WithmeError as exc:
            self.error_once(f"decode:{problem_kind(exc)}",
                            f"withme: {self.image_topic}: image dropped: {exc}")
            self.counts.bad += 1
            return None

    def _on_image(self, msg: Any) -> None:
        """rospy's callback: the image into the slot (replacing a stale one), at once."""
        arrived = time.perf_counter()
        stamp = header_stamp(msg._buff)
        with self._slot_cond:
            self.counts.arrived(stamp)
            if self._slot is not None:
                self.counts.replaced += 1
            self._slot = (msg, arrived)
            self._slot_cond.notify()

    def _work(self) -> None:
        """The worker: the latest image through the core, one at a time, until closed;
        while no image waits, the re-identification's pending samples are described
        ahead (one at a time: an image that comes waits for one descriptor at most)."""
        while True:
            with self._slot_cond:
                while self._slot is None and not self._closed:
                    if self._describe_ahead():
                        continue
                    self._slot_cond.wait(0.5)
                if self._closed:
                    return
                assert self._slot is not None
                msg, arrived = self._slot
                self._slot = None
            try:
                self._process(msg, arrived)
            except Exception as exc:  # never let the worker die: say it, go on
                self.error_once(f"worker:{type(exc).__name__}",
                                f"withme: an image failed: {type(exc).__name__}: {exc}")
                self.counts.bad += 1

    def _describe_ahead(self) -> bool:
        """One pending appearance sample described (see
        :meth:`withme.people.identity.PersonTracker.describe_ahead`), the slot's lock released
        meanwhile; False when there is none (or the core has no person tracker)."""
        persons = getattr(self.core, "persons", None)
        if persons is None or not hasattr(persons, "describe_ahead"):
            return False
        self._slot_cond.release()
        try:
            with self._lock:
                return bool(persons.describe_ahead())
        finally:
            self._slot_cond.acquire()

    def _new_origin(self, stamp: int) -> None:
        """Time went back (a new bag, a loop, simulated time): ``t`` goes on one period
        after the last image's, from this image's stamp; TF from the old time is dropped."""
        period = self.counts.period or 1 / 30
        t_next = round(self._last_t + period, 4)
        self._origin = stamp - round(t_next * 1e9)
        self.time_origins += 1
        self.tf_buffer.clear()
        log("warn", f"withme: time went back from {self._last_stamp / 1e9:.3f} s to "
            f"{stamp / 1e9:.3f} s on {self.image_topic} (a bag played again, a loop, "
            f"simulated time?): new time origin, t goes on at {t_next:.3f} s")

    def _process(self, msg: Any, arrived: float) -> None:
        decoded = self._decode(msg)
        if decoded is None:
            return
        header, image = decoded
        stamp = int(header.stamp.to_nsec())
        with self._lock:
            if self._closed:
                return
            if stamp == self._last_stamp:
                self.warn_once("order", f"withme: {self.image_topic}: two images stamped "
                               f"{stamp / 1e9:.3f} s: the second dropped")
                self.counts.out_of_order += 1
                return
            if stamp < self._last_stamp:
                self._new_origin(stamp)
            if not self._camera_seen:
                self.warn_once("no camera_info", f"withme: no camera_info on "
                               f"{self.camera_info_topic} yet: the head poses assume a "
                               "60-degree horizontal field of view until one comes")
            if self._origin is None:
                self._origin = stamp
            self._last_stamp = stamp
            t = round((stamp - self._origin) / 1e9, 4)
            self._last_t = t
            if self.tf_targets is not None:
                self.tf_targets.update(header.frame_id, stamp, t)
            try:
                frame = self.core.process(image, t, self.frames)
            except WithmeError as exc:
                self.error_once(f"core:{problem_kind(exc)}",
                                f"withme: image at {stamp / 1e9:.3f} s dropped: {exc}")
                self.counts.bad += 1
                return
            size = (int(image.shape[1]), int(image.shape[0]))
            # the persons' links first: a subscriber that sees a person on
            # /humans/persons/tracked finds their face_id latched, and one that no longer
            # sees a face or a person on /tracked finds their topics gone
            self._persons(frame, stamp)
            for message in frame_messages(frame, stamp, header.frame_id, size, self.window,
                                          ids=self.face_id):
                self._publish(message)
            self._faces(frame, image, stamp, header.frame_id)
            done = time.perf_counter()
            if self.frames >= WARMUP_IMAGES:
                self.latencies.append(done - arrived)
            with self._slot_cond:
                self._recent.append((done, done - arrived))
            for sink in self.sinks:
                try:
                    sink.write(frame)
                except (WithmeError, OSError) as exc:  # e.g. a full disk: the bus goes on
                    self.error_once(f"sink:{type(sink).__name__}",
                                    f"withme: {type(sink).__name__} failed: {exc}")
            self.frames += 1
            self.counts.processed += 1

    # -- faces -----------------------------------------------------------------------------
    def face_id(self, person: int) -> str:
        """The published id of the core's ``person``: five random letters, drawn at first
        sight and kept (REP-155's short random ids: two nodes do not collide)."""
        pid = self._ids.get(person)
        if pid is None:
            taken = set(self._ids.values())
            while pid is None or pid in taken:
                pid = "".join(self._rng.choice(ID_LETTERS) for _ in range(5))
            self._ids[person] = pid
        return pid

    def _faces(self, frame: Any, image: Any, stamp: int, frame_id: str) -> None:
        """``/humans/faces/<id>/cropped`` of each face in view (built only for subscribers;
        the per-face topics of faces that left were unregistered by :meth:`_persons`)."""
        from withme.io.rosimage import bgr_to_image

        now: set[str] = set()
        h, w = image.shape[:2]
        for p in frame.persons:
            if p.pose is None:
                continue
            pid = self.face_id(p.person)
            now.add(pid)
            topic = cropped_topic(pid)
            pub = self._publishers.get(topic)
            if pub is None:
                self._advertise(Message(topic, "sensor_msgs/Image", stamp, {}))
                pub = self._publishers.get(topic)
            if pub is None or pub.get_num_connections() == 0:
                continue
            x, y, bw, bh = (round(float(v)) for v in p.pose.box)
            x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + bw, w), min(y + bh, h)
            if x1 <= x0 or y1 <= y0:
                continue
            cw, ch, step, pixels = bgr_to_image(image[y0:y1, x0:x1].copy(), "bgr8")
            self._publish(Message(topic, "sensor_msgs/Image", stamp, {
                "header": header(stamp, frame_id), "height": ch, "width": cw,
                "encoding": "bgr8", "is_bigendian": 0, "step": step, "data": pixels}))
        self._in_view = now

    def _persons(self, frame: Any, stamp: int) -> None:
        """The latched ``/humans/persons/<key>/face_id`` and ``anonymous`` of each person
        who came in view; the per-person topics of those who left, and the per-face topics
        of the faces that left, are unregistered (REP-155)."""
        messages, left = self.person_links.update(frame, stamp, self.face_id)
        for key in left:
            for topic in person_topics(key):
                self._unadvertise(topic)
        faces = {self.face_id(p.person) for p in frame.persons if p.pose is not None}
        for pid in self._in_view - faces:
            for topic in (roi_topic(pid), cropped_topic(pid)):
                self._unadvertise(topic)
        self._in_view &= faces
        for message in messages:
            self._publish(message)

    # -- status ----------------------------------------------------------------------------
    def status_values(self, period: float) -> tuple[int, str, dict[str, str]]:
        """(level, message, key -> value) of the status over the last ``period`` seconds:
        level 0 (OK) or 1 (WARN: images dropped in that time, or a latency over
        :data:`LATENCY_BOUND`)."""
        now = time.perf_counter()
        with self._slot_cond:
            while self._recent and self._recent[0][0] < now - period:
                self._recent.popleft()
            recent = sorted(1000 * lat for _, lat in self._recent)
            c = self.counts
            values = {"images received": c.received, "images processed": c.processed,
                      "dropped (replaced by a newer image)": c.replaced,
                      "dropped (missing from the stamps)": c.missing,
                      "dropped (bad)": c.bad, "dropped (out of order)": c.out_of_order,
                      "time origins": self.time_origins}
        rate = len(recent) / period
        med = recent[len(recent) // 2] if recent else float("nan")
        p99 = recent[min(len(recent) - 1, int(0.99 * len(recent)))] if recent else float("nan")
        top = recent[-1] if recent else float("nan")
        out = {k: str(v) for k, v in values.items()}
        out.update({"processing rate (Hz)": f"{rate:.1f}",
                    "camera rate (Hz)": f"{1 / c.period:.1f}" if c.period else "unknown",
                    "latency median (ms)": f"{med:.1f}", "latency p99 (ms)": f"{p99:.1f}",
                    "latency max (ms)": f"{top:.1f}"})
        previous = getattr(self, "_reported_dropped", 0)
        self._reported_dropped = c.dropped
        slow = bool(recent) and top > 1000 * LATENCY_BOUND
        level = 1 if (c.dropped > previous or slow) else 0
        message = (f"{rate:.1f} Hz, {c.dropped - previous} dropped, p99 {p99:.0f} ms"
                   if recent else "no images")
        return level, message, out

    def _report(self, period: float) -> None:
        import rospy
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

        name = f"withme: {rospy.get_name()}"
        while not self._closed:
            time.sleep(period)
            if self._closed or rospy.is_shutdown():
                return
            level, message, values = self.status_values(period)
            array = DiagnosticArray()
            array.header.stamp = rospy.Time.now()
            array.status = [DiagnosticStatus(
                level=level, name=name, message=message, hardware_id=self.image_topic,
                values=[KeyValue(k, v) for k, v in values.items()])]
            try:
                self._diagnostics.publish(array)
            except rospy.ROSException:
                return

    # -- TF --------------------------------------------------------------------------------
    def _lookup(self, target: str, source: str, stamp_ns: int) -> Transform | None:
        import rospy
        import tf2_ros

        errors = (tf2_ros.LookupException, tf2_ros.ConnectivityException,
                  tf2_ros.ExtrapolationException, tf2_ros.InvalidArgumentException)
        stamp = rospy.Time(stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        try:
            ts = self.tf_buffer.lookup_transform(target, source, stamp)
        except errors:
            try:  # the latest, if it is recent enough
                ts = self.tf_buffer.lookup_transform(target, source, rospy.Time(0))
            except errors:
                return None
            if abs(ts.header.stamp.to_nsec() - stamp_ns) > self.tf_tolerance * 1e9:
                return None
        tr, q = ts.transform.translation, ts.transform.rotation
        return Transform.from_quaternion((q.x, q.y, q.z, q.w), (tr.x, tr.y, tr.z))

    # -- outputs ---------------------------------------------------------------------------
    def _publish(self, message: Message) -> None:
        import rospy

        from withme.ros.messages import to_ros

        if rospy.core.is_shutdown_requested() or rospy.is_shutdown():
            return  # rospy's topics are (being) closed
        pub = self._publishers.get(message.topic)
        if pub is None:
            self._advertise(message)
            pub = self._publishers.get(message.topic)
            if pub is None:
                return  # being registered (the master is away): later messages go out
        try:
            pub.publish(to_ros(message))
        except rospy.ROSException:  # closed meanwhile (rospy shut down): nothing more goes
            pass

    def _advertise(self, message: Message) -> None:
        """Create the topic's publisher; in a thread when the master is away (rospy blocks
        until the master knows it)."""
        import rospy

        from withme.ros.messages import message_class

        topic, msgtype, latch = message.topic, message.msgtype, message.latched
        if topic in self._pending:
            return

        def create() -> None:
            pub = rospy.Publisher(bus_name(topic), message_class(msgtype), queue_size=10,
                                  latch=latch)
            self._publishers[topic] = pub
            self._registered.append((pub.resolved_name, msgtype, "pub"))
            self._pending.discard(topic)

        self._pending.add(topic)
        if self.master_online:
            create()
        else:
            threading.Thread(target=create, daemon=True).start()

    def _unadvertise(self, topic: str) -> None:
        """Unregister the publisher of ``topic`` (a face that left)."""
        pub = self._publishers.pop(topic, None)
        if pub is None:
            return
        self._registered = [r for r in self._registered if r[0] != pub.resolved_name]
        try:
            pub.unregister()
        except Exception as exc:  # the master away: it forgets the node's topics anyway
            self.warn_once("unregister", f"withme: unregistering {topic} failed: {exc}")

    # -- the master ------------------------------------------------------------------------
    def _watch_master(self, period: float) -> None:
        import rosgraph
        import rospy

        uri = rosgraph.get_master_uri()
        while not rospy.is_shutdown() and not self._closed:
            time.sleep(period)
            online = rosgraph.is_master_online(uri)
            if online == self.master_online:
                continue
            self.master_online = online
            if not online:
                log("err", f"withme: the ROS master at {uri} is gone; publishing goes on to "
                    "the subscribers connected, new ones find the node once it is back")
            else:
                n = self._register_again(uri)
                log("warn", f"withme: the ROS master at {uri} is back; {n} topics "
                    "registered again")

    def _register_again(self, uri: str) -> int:
        """Tell a (restarted) master every topic of this node, and connect to the publishers
        it knows (the node's own ``publisherUpdate``)."""
        import rosgraph
        import rospy

        caller = rospy.get_name()
        node_uri = rospy.get_node_uri()
        master = rosgraph.Master(caller, master_uri=uri)
        me = xmlrpc.client.ServerProxy(node_uri)
        n = 0
        for topic, msgtype, kind in list(self._registered):
            try:
                if kind == "pub":
                    master.registerPublisher(topic, msgtype, node_uri)
                else:
                    publishers = master.registerSubscriber(topic, msgtype, node_uri)
                    me.publisherUpdate("/master", topic, publishers)
                n += 1
            except Exception as exc:  # the master went away again: the watchdog retries
                log("warn", f"withme: registering {topic} again failed: {exc}")
                self.master_online = False
                return n
        return n

    def close(self) -> None:
        """Stop taking images, let the worker finish its image, close the other sinks
        (their files complete) and log the counts."""
        with self._slot_cond:
            if self._closed:
                return
            self._closed = True
            if self._slot is not None:
                self.counts.left += 1
                self._slot = None
            self._slot_cond.notify_all()
        for sub in self._subs:
            sub.unregister()
        self._worker.join(30)
        with self._lock:
            for sink in self.sinks:
                sink.close()
        c = self.counts
        line = (f"withme: {c.processed} images processed of {c.received} received; "
                f"{c.dropped} dropped ({c.replaced} replaced by a newer one, {c.missing} "
                f"missing from the stamps, {c.bad} bad, {c.out_of_order} out of order, {c.left} "
                f"left at the end)")
        if self.latencies:
            ms = sorted(1000 * v for v in self.latencies)
            line += (f"; from arrival to publication (after the first {WARMUP_IMAGES}): "
                     f"median {ms[len(ms) // 2]:.2f} ms, "
                     f"p99 {ms[min(len(ms) - 1, int(0.99 * len(ms)))]:.2f} ms")
        log("info", line)
