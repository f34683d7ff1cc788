"""``withme scene preview|check|fit``: see a scene in the camera's view, check it against a
run, fit it to data (:mod:`withme.cli.scene_fit`).

Each sub-command is a ``(add_parser, run)`` pair in :data:`SUBCOMMANDS`.
"""

from __future__ import annotations

import argparse
import csv
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from withme.errors import ConfigurationError, InputFileError

PREVIEW_HELP = """\
The scene's targets drawn into the camera image (outline and name; hidden parts dashed;
targets outside the image marked at its border with their way), a top view and a side view
(camera, targets, seats, people and their head and gaze rays), a legend. INPUT: an image,
a video or a session folder of `withme track` (its pose.csv gives the people; its video,
when the file named in pose.csv is there, the image); the people of an image or a video
without --poses are found by the head-pose estimator on the frames drawn. Writes
DIR/preview.png for an image, DIR/preview_1.png ... for a few frames of a video.
"""

CHECK_HELP = """\
Per target: the share of frames in focus, in view (in the image) and occluded, its
distance and angular size from each person; warnings (a target in focus on nearly every
frame or never, people whose gaze misses every target most of the time, targets behind the
camera and the people, targets inside a person); an angular map per person (head and gaze
directions against each target's direction and tolerance). INPUT: a session folder or a
pose table (pose.csv, OpenFace). Writes DIR/scene_check.csv, DIR/scene_check.json and
DIR/scene_check_<person>.png (DIR: --out, default the session folder or the pose table's).
`withme track`, `attend` and `ros --out` check the scene at the end of every run.
"""


def _common(parser: argparse.ArgumentParser) -> None:
    from withme.cli.attentionargs import (
        add_attention_arguments,
        add_field_arguments,
        add_study_arguments,
    )

    add_study_arguments(parser, phases=False)
    parser.add_argument("--camera-info", type=Path, metavar="FILE",
                        help="OpenCV calibration or ROS camera_info YAML (default: 60-degree "
                        "horizontal field of view)")
    add_field_arguments(parser)
    add_attention_arguments(parser)


def add_preview(sub: Any) -> None:
    parser = sub.add_parser("preview", help="draw the scene into the camera's image, from "
                            "above and from the side", description=PREVIEW_HELP,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", type=Path, metavar="INPUT",
                        help="image, video or session folder")
    _common(parser)
    parser.add_argument("--poses", type=Path, metavar="POSES.csv",
                        help="pose table of the people (default: the session folder's)")
    parser.add_argument("--frames", type=int, default=None, metavar="N",
                        help="frames drawn from a video (default 4)")
    parser.add_argument("--method", default=None, metavar="NAME",
                        help="head-pose method for the faces of an image or video given "
                        "without poses (default: as withme track)")
    parser.add_argument("--no-faces", action="store_true",
                        help="an image or video without poses: draw no people (do not "
                        "look for faces)")
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    parser.set_defaults(run=run_preview)


def add_check(sub: Any) -> None:
    parser = sub.add_parser("check", help="check the scene against the people of a run",
                            description=CHECK_HELP,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("input", type=Path, metavar="INPUT|POSES.csv",
                        help="session folder or pose table")
    _common(parser)
    parser.add_argument("--out", type=Path, metavar="DIR",
                        help="output folder (default: the session folder, or the pose "
                        "table's folder)")
    parser.add_argument("--no-figures", action="store_true", help="no angular maps")
    parser.add_argument("--quiet", action="store_true", help="no summary")
    parser.set_defaults(run=run_check)


#: ``withme scene`` sub-commands: name -> the function adding its parser.
def add_fit(sub: Any) -> None:
    from withme.cli import scene_fit

    scene_fit.add_parser(sub)


SUBCOMMANDS: dict[str, Callable[[Any], None]] = {"preview": add_preview, "check": add_check,
                                                 "fit": add_fit}


def add_parser(subparsers: Any) -> None:
    parser = subparsers.add_parser("scene", help="see, check and fit a scene (preview, check, "
                                   "fit)", description="See a scene in the camera's view, "
                                   "check it against the people of a run, fit it to data.")
    sub = parser.add_subparsers(dest="scene_command", metavar="SUBCOMMAND",
                                help=", ".join(SUBCOMMANDS))
    for add in SUBCOMMANDS.values():
        add(sub)
    parser.set_defaults(run=lambda args: _no_subcommand(parser))


def _no_subcommand(parser: argparse.ArgumentParser) -> int:
    parser.print_help(sys.stderr)
    return 2


def _inputs(args: argparse.Namespace) -> tuple[Any, Any, Any, Any]:
    """(scene, config, attention settings, camera) of the options."""
    from withme.attention.cone import check_fov
    from withme.cli.attentionargs import attention_from_args, study_from_args
    from withme.io.camerafile import read_camera_info

    check_fov(args.fov)
    scene, config = study_from_args(args)
    camera = read_camera_info(args.camera_info) if args.camera_info else None
    return scene, config, attention_from_args(args), camera


def _read_poses(path: Path) -> Any:
    from withme.io.posetable import read_pose_table

    if not path.is_file():
        raise InputFileError(f"{path}: pose table not found.")
    table = read_pose_table(path)
    if not len(table):
        raise InputFileError(f"{path}: the pose table has no rows.")
    return table


def session_video(folder: Path) -> Path | None:
    """The video a session folder's ``pose.csv`` names in its ``source`` column, if it is
    there."""
    try:
        with (folder / "pose.csv").open(encoding="utf-8", newline="") as f:
            row = next(csv.DictReader(f), None)
    except (OSError, UnicodeDecodeError):
        return None
    source = (row or {}).get("source") or ""
    p = Path(source)
    return p if source and not source.startswith("<") and p.is_file() else None


def run_preview(args: argparse.Namespace) -> int:
    from withme.fitting.preview import PREVIEW_FRAMES, preview

    scene, _, settings, camera = _inputs(args)
    source: Path | None = args.input
    poses_path: Path | None = args.poses
    if not args.input.exists():
        raise InputFileError(
            f"{args.input}: not found (expected an image, a video or a session folder)."
        )
    if args.input.is_dir():
        if not (args.input / "pose.csv").is_file():
            raise InputFileError(f"{args.input}: a folder, but not a session folder (no pose.csv).")
        poses_path = poses_path or args.input / "pose.csv"
        source = session_video(args.input)
    poses = _read_poses(poses_path) if poses_path is not None else None
    count = PREVIEW_FRAMES if args.frames is None else args.frames
    if count < 1:
        raise ConfigurationError(f"Expected --frames of at least 1, but got {count}.")
    size = None
    if source is None:
        if camera is None or camera.width <= 0:
            raise InputFileError(
                f"{args.input}: the video named in pose.csv is not there; give "
                "--camera-info with the image size to draw on a blank image."
            )
        size = (camera.width, camera.height)
    estimator = None
    if poses is None and source is not None and not args.no_faces:
        from withme.pipeline.track import make_estimator

        estimator = make_estimator(args.method, camera, 4)
    frames = preview(source, scene, args.out, poses, camera, settings, count, size, estimator)
    print(f"{len(frames)} preview frame{'s' if len(frames) != 1 else ''} -> "
          + ", ".join(str(f.path) for f in frames), file=sys.stderr)
    return 0


def run_check(args: argparse.Namespace) -> int:
    from withme.fitting.check import check_pose_table

    scene, config, settings, camera = _inputs(args)
    path: Path = args.input
    if path.is_dir():
        if not (path / "pose.csv").is_file():
            raise InputFileError(f"{path}: a folder, but not a session folder (no pose.csv).")
        table_path, out = path / "pose.csv", args.out or path
    elif path.is_file() and path.suffix.lower() in (".csv", ".txt"):
        table_path, out = path, args.out or path.parent
    elif path.is_file():
        raise ConfigurationError(
            f"{path}: scene check reads poses: give a pose table or a session "
            f"folder; for a video run `withme track {path} --scene "
            f"{args.scene} --out DIR` (it checks the scene at its end)."
        )
    else:
        raise InputFileError(f"{path}: not found (expected a session folder or a pose table).")
    table = _read_poses(table_path)
    video = session_video(path) if path.is_dir() else None
    if camera is None and video is not None:  # the image size, for "in view"
        from withme.fitting.preview import read_frames
        from withme.geometry.camera import CameraIntrinsics

        _, _, image = read_frames(video, [0])[0]
        camera = CameraIntrinsics.from_image_size(image.shape[1], image.shape[0])
    check = check_pose_table(table, scene, config, settings, camera)
    files = check.write(out)
    if not args.no_figures:
        from withme.fitting.figures import write_check_figures

        files += [p for p, _ in write_check_figures(check, out)]
    if not args.quiet:
        print(check.summary(), file=sys.stderr)
    check.warn()
    if not args.quiet:
        print("-> " + ", ".join(str(f) for f in files), file=sys.stderr)
    return 0


def report_check(check: Any, quiet: bool = False) -> None:
    """The end of a run: the check's summary (unless ``quiet``) and its warnings."""
    if check is None:
        return
    if not quiet:
        print(check.summary(), file=sys.stderr)
    check.warn()
