"""``withme ros``: the ROS 1 node (faces, focus and with-me-ness on the robot's bus).

Every option is also a private ROS parameter of the node (``~scene``, ``~preset``, ``~fov``,
``~image_topic``, ...: the option's name with ``_`` for ``-``); an option given on the command
line wins over the parameter. ``~tf_targets`` is a dictionary ``{target: tf_frame}``.
Remapping arguments (``name:=value``, as roslaunch passes them) are left to rospy.
The node refuses to start when a live node of its name is registered (rospy would shut that
one down); ``--anonymous`` gives it a unique name instead.
"""

from __future__ import annotations

import argparse
from typing import Any

from withme.defaults import DEFAULT_FOV, DEFAULT_MAX_PEOPLE

DESCRIPTION = """\
A ROS 1 node (rospy) on the online core of `withme track`: it subscribes to the images of a
camera (sensor_msgs/Image in bgr8, rgb8, mono8, bgra8, rgba8, yuv422, yuv422_yuy2, or
sensor_msgs/CompressedImage), their camera_info, and phase changes on a std_msgs/String topic
(the lines of `withme track --phases -`), and publishes, stamped with each image's stamp:
TF face_<id> and gaze_<id> (REP-155), /humans/faces/tracked (hri_msgs/IdsList),
/humans/faces/<id>/roi (hri_msgs/NormalizedRegionOfInterest2D), /humans/persons/tracked and
/humans/persons/known (hri_msgs/IdsList), the latched /humans/persons/<key>/face_id
(std_msgs/String) and anonymous (std_msgs/Bool), /withme/focus (withme_msgs/Focus) and
/withme/withmeness (withme_msgs/WithMeness) per person, and the latched
/withme/description (std_msgs/String, JSON), and a diagnostic_msgs status on /diagnostics
once a second. Topic names other than /tf and /diagnostics are relative: they follow the
node's namespace (__ns:=NS) and remappings (from:=to). Face ids are short random ids
(REP-155), unique across nodes; a person's key is person_<n>, the key of the session
folder's tables (--out), and face_id links it to the person's face;
/humans/faces/<id>/cropped carries the face's crop, and a face's and a person's topics are
unregistered when they leave. Scene targets named in --tf-target (or
~tf_targets) follow TF frames, looked up at the image's stamp from its frame_id.
"""

#: option -> default (the ROS parameter ``~option`` is read when the option is not given)
DEFAULTS: dict[str, Any] = {
    "scene": None,
    "preset": None,
    "config": None,
    "attention": None,  # withme.attention.models.DEFAULT_ATTENTION, as withme track
    "fov": DEFAULT_FOV,
    "points": False,
    "occlusion": False,
    "method": None,
    "mesh_mirror": True,
    "max_people": DEFAULT_MAX_PEOPLE,
    "camera_info": None,
    "image_topic": "camera/image_raw",
    "camera_info_topic": None,
    "phase_topic": "withme/phase",
    "tf_targets": {},
    "tf_tolerance": 0.5,
    "out": None,
    "node_name": "withme",
}


def add_parser(subparsers: Any) -> None:
    from withme.cli.attentionargs import add_field_arguments

    parser = subparsers.add_parser(
        "ros",
        help="the ROS 1 node: faces, focus and with-me-ness on the bus (needs rospy)",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--scene", metavar="FILE|NAME", help="scene TOML or built-in name")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--preset", metavar="NAME", help="built-in study configuration")
    group.add_argument("--config", metavar="FILE", help="study configuration TOML")
    parser.add_argument("--attention", metavar="MODEL",
                        help="attention model: paper, eyehead or probabilistic (default: "
                        "withme track's)")
    add_field_arguments(parser, defaults=False)
    parser.add_argument("--method", metavar="NAME", help="head-pose method")
    from withme.cli.common import add_mesh_mirror_option

    add_mesh_mirror_option(parser, default=None)  # None: the parameter ~mesh_mirror
    parser.add_argument("--max-people", type=int, metavar="N", help="faces followed at once")
    parser.add_argument("--camera-info", metavar="FILE",
                        help="calibration file used until camera_info arrives")
    parser.add_argument("--image-topic", metavar="TOPIC",
                        help="images (default camera/image_raw, in the node's namespace)")
    parser.add_argument("--camera-info-topic", metavar="TOPIC",
                        help="default: camera_info next to the image topic")
    parser.add_argument("--phase-topic", metavar="TOPIC",
                        help="phase changes, std_msgs/String (default withme/phase)")
    parser.add_argument("--tf-target", action="append", metavar="NAME=FRAME",
                        help="scene target NAME follows TF frame FRAME (repeatable)")
    parser.add_argument("--tf-tolerance", type=float, metavar="S",
                        help="how far from the image's stamp a TF sample is used (0.5 s)")
    parser.add_argument("--out", metavar="DIR",
                        help="also write the session folder (focus.csv, withmeness.csv...)")
    parser.add_argument("--node-name", metavar="NAME", help="the node's name (withme)")
    parser.add_argument("--anonymous", action="store_true",
                        help="a unique node name (NAME_<random>): several nodes side by side; "
                        "without it, the node refuses to start when its name is taken")
    from withme.cli.serveargs import add_serve_arguments

    add_serve_arguments(parser)  # the live view (command line only, not ROS parameters)
    parser.add_argument("remaps", nargs="*", metavar="NAME:=VALUE",
                        help="ROS remapping arguments (for rospy)")
    parser.set_defaults(run=run)


def settings_from(args: argparse.Namespace, get_param: Any) -> dict[str, Any]:
    """Each setting from the command line, else the private ROS parameter, else the
    default. ``get_param(name, default)`` reads ``~name``."""
    out: dict[str, Any] = {}
    for name, default in DEFAULTS.items():
        given = getattr(args, name, None)
        if name == "tf_targets":
            from withme.cli.bagargs import parse_tf_targets

            given = parse_tf_targets(args.tf_target) if args.tf_target else None
        out[name] = given if given is not None else get_param(name, default)
    return out


def run(args: argparse.Namespace) -> int:
    from withme.errors import ConfigurationError
    from withme.ros import require_rospy

    bad = [r for r in args.remaps if ":=" not in r]
    if bad:
        raise ConfigurationError(
            f"Unexpected arguments {' '.join(bad)} (ROS remappings are NAME:=VALUE)."
        )
    require_rospy()
    import rospy

    from withme.ros.node import route_warnings_to_rospy

    name = str(args.node_name or DEFAULTS["node_name"])
    if not args.anonymous:
        check_name_free(name)
    reasons: list[str] = []
    rospy.init_node(name, anonymous=bool(args.anonymous))
    rospy.core.add_preshutdown_hook(reasons.append)
    route_warnings_to_rospy()
    node = build_node(settings_from(args, lambda n, d: rospy.get_param("~" + n, d)),
                      serve=args)
    try:
        rospy.spin()
    finally:
        node.close()
    from withme.cli.scene import report_check
    from withme.fitting.check import SceneCheckSink

    for sink in node.sinks:  # the scene check of the session folder (with --out)
        if isinstance(sink, SceneCheckSink):
            report_check(sink.check)
    if reasons and "new node registered with same name" in reasons[0]:
        raise ConfigurationError(
            f"{rospy.get_name()}: shut down by the ROS master: another node "
            "took this name (give each node its own --node-name, or "
            "--anonymous)."
        )
    return 0


def check_name_free(name: str) -> None:
    """Refuse (WithmeError) when a live node of this name (resolved in the namespace of
    ``__ns:=``/``ROS_NAMESPACE``, or ``__name:=``) is registered: rospy would shut it down.
    A registration whose node does not answer (killed) is no obstacle."""
    import socket
    import sys
    import xmlrpc.client

    import rosgraph
    import rosgraph.names

    mappings = rosgraph.names.load_mappings(sys.argv)
    base = mappings.get("__name", name)
    resolved = rosgraph.names.ns_join(rosgraph.names.get_ros_namespace(argv=sys.argv), base)
    master = rosgraph.Master("/withme_name_check")
    try:
        uri = master.lookupNode(resolved)
    except rosgraph.MasterError:
        return  # not registered
    except (OSError, rosgraph.MasterException):
        return  # no master: init_node says so, as it always does
    previous = socket.getdefaulttimeout()
    socket.setdefaulttimeout(2.0)
    try:
        reply: Any = xmlrpc.client.ServerProxy(str(uri)).getPid("/withme_name_check")
        pid = int(reply[2])
    except (OSError, xmlrpc.client.Error, TypeError, ValueError, IndexError):
        return  # registered, but gone (or not a ROS node)
    finally:
        socket.setdefaulttimeout(previous)
    from withme.errors import ConfigurationError

    raise ConfigurationError(
        f"A node named {resolved} is running already (pid {pid}, {uri}): "
        "starting another one would shut it down. Give this one another name "
        "(--node-name NAME or __name:=NAME), a namespace (__ns:=NS), or "
        "--anonymous."
    )


def build_node(settings: dict[str, Any], serve: argparse.Namespace | None = None) -> Any:
    """The node of ``settings`` (see :data:`DEFAULTS`), on the core of :func:`build_core`.
    ``serve``: the ``--serve`` options of the live view (fed the node's frames; its buttons
    feed the core's phases, as the phase topic does)."""
    from withme.ros.node import WithmeNode

    s = settings
    core, tf_frames = build_core(s)
    sinks: list[Any] = []
    if s["out"]:
        from withme.pipeline.outputs.session import SessionWriter

        sinks.append(SessionWriter(s["out"], str(s["image_topic"])))
        from withme.fitting.check import SceneCheckSink
        from withme.io.camerafile import read_camera_info

        camera = read_camera_info(s["camera_info"]) if s["camera_info"] else None
        sinks.append(SceneCheckSink(core.scene, core.attention_settings, camera, s["out"]))
    if serve is not None and getattr(serve, "serve", None) is not None:
        from withme.cli.serveargs import start_live_view

        sinks.append(start_live_view(serve, core.scene, core.config, core.phases, s["out"],
                                     float(s["fov"])))
    described = {k: v for k, v in s.items() if k not in ("tf_targets",)}
    return WithmeNode(core, image_topic=s["image_topic"],
                      camera_info_topic=s["camera_info_topic"], phase_topic=s["phase_topic"],
                      tf_frames=tf_frames, tf_tolerance=float(s["tf_tolerance"]), sinks=sinks,
                      settings=described)


def build_core(settings: dict[str, Any]) -> tuple[Any, dict[str, str]]:
    """The online core of the node of ``settings`` (see :data:`DEFAULTS`; no ROS needed),
    the one ``withme track`` builds: the same estimator, person tracker, shot cuts and
    attention options; and the TF frame of each scene target that follows one."""
    from withme.attention.cone import check_fov
    from withme.data.phases import PhaseFeed
    from withme.errors import ConfigurationError
    from withme.io.configfile import load_study
    from withme.people.appearance import ShotCutDetector, default_appearance
    from withme.pipeline.online import OnlineCore
    from withme.pipeline.track import make_estimator

    s = settings
    if not s["scene"]:
        raise ConfigurationError(
            "withme ros needs a scene: --scene FILE|NAME or the parameter ~scene."
        )
    fov = check_fov(s["fov"])
    scene, config, camera = load_study(str(s["scene"]), s["preset"] or None,
                                       s["config"] or None, s["camera_info"] or None)
    tf_targets = s["tf_targets"]
    if not isinstance(tf_targets, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in tf_targets.items()
    ):
        raise ConfigurationError(
            f"Expected ~tf_targets as {{target: tf_frame}}, got {tf_targets!r}."
        )
    tf_frames = dict(tf_targets)
    for name in scene.targets:  # targets whose scene entry names a TF frame
        tf_frame = getattr(scene.frames[name], "tf_frame", None)
        if tf_frame and name not in tf_frames:
            tf_frames[name] = tf_frame
    for flag in ("points", "occlusion", "mesh_mirror"):  # a ROS parameter may be a string
        if not isinstance(s[flag], bool):
            raise ConfigurationError(f"Expected ~{flag} true or false, got {s[flag]!r}.")
    max_people = int(s["max_people"])
    estimator = make_estimator(s["method"], camera, max_people, mesh_mirror=s["mesh_mirror"])
    from withme.attention.registry import model_names, model_spec
    from withme.defaults import DEFAULT_ATTENTION, DESCRIBE_BUDGET

    attention = s["attention"] or DEFAULT_ATTENTION
    if model_spec(attention) is None:
        raise ConfigurationError(
            f"Unknown attention model {attention!r}; expected one of {', '.join(model_names())}."
        )
    core = OnlineCore(scene, config, estimator=estimator, max_people=max_people,
                      appearance=default_appearance(), describe_budget=DESCRIBE_BUDGET,
                      cuts=ShotCutDetector(), fov=fov,
                      use_size=not s["points"], occlusion=s["occlusion"],
                      phases=PhaseFeed(), attention=attention)
    return core, tf_frames
