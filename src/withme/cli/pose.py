"""``withme pose INPUTS --out FILE.csv``: head poses of every face in images or videos."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from withme.defaults import DEFAULT_MAX_FACES
from withme.errors import ConfigurationError, OutputError


def add_parser(subparsers: Any) -> None:
    from withme.pose import DEFAULT_METHOD, methods, summaries

    parser = subparsers.add_parser(
        "pose",
        help="head pose of every face in images, folders of images or videos",
        description=(
            "Head pose of every face: one CSV row per face per frame, "
            "source,frame,t,face,yaw,pitch,roll,x,y,z,quality (degrees in the AFLW2000-3D "
            "Pose_Para convention; x, y, z the sellion in the camera optical frame, metres)."
        ),
    )
    parser.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="image, folder of images, video file, or camera index",
    )
    parser.add_argument(
        "--out", required=True, type=Path, metavar="FILE.csv", help="the CSV file to write"
    )
    listed = "; ".join(f"{name}: {text}" for name, text in summaries().items())
    parser.add_argument(
        "--method",
        default=None,
        choices=methods(),
        help=f"head-pose method ({listed}; default: {DEFAULT_METHOD}, or the first that "
        "can run here)",
    )
    parser.add_argument(
        "--camera-info",
        type=Path,
        metavar="FILE",
        help="OpenCV calibration (YAML/XML) or ROS camera_info YAML; default: "
        "60-degree horizontal field of view, centred principal point",
    )
    parser.add_argument(
        "--annotate",
        type=Path,
        metavar="OUT",
        help="write annotated frames: a video (.mp4/.avi) for a video "
        "input, else a folder of images",
    )
    parser.add_argument(
        "--max-faces",
        type=int,
        default=DEFAULT_MAX_FACES,
        metavar="N",
        help=f"at most N faces per frame, the best-fitting first (default: {DEFAULT_MAX_FACES})",
    )
    parser.add_argument(
        "--no-smoothing", action="store_true", help="disable the one-euro smoothing on videos"
    )
    from withme.cli.common import add_mesh_mirror_option, add_progress_options

    add_mesh_mirror_option(parser)
    add_progress_options(parser, "no progress bar and no closing summary")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.cli.common import progress_choice, summary
    from withme.io.camerafile import read_camera_info
    from withme.io.files import (
        check_output_file,
        check_output_folder,
        refuse_overwriting_inputs,
        same_path,
    )
    from withme.io.posecsv import PoseCsvWriter
    from withme.io.video import open_source
    from withme.pipeline.track import make_estimator
    from withme.progress import bar

    refuse_overwriting_inputs([*args.inputs, args.camera_info],
                              [(args.out, "pose table"), (args.annotate, "annotated output")])
    if args.annotate is not None and same_path(args.annotate, args.out):
        raise ConfigurationError(
            f"{args.annotate}: --annotate is the pose table --out; give the "
            "annotated frames a path of their own."
        )
    check_output_file(args.out, "pose table")  # where it writes, before any work
    if args.annotate is not None:
        if args.annotate.suffix.lower() in (".mp4", ".avi", ".mov", ".mkv"):
            check_output_file(args.annotate, "annotated video")
        else:
            check_output_folder(args.annotate, "folder of annotated frames")
    camera = read_camera_info(args.camera_info) if args.camera_info else None
    sources = [open_source(s) for s in args.inputs]  # fail early on a bad input
    if args.max_faces < 1:
        raise ConfigurationError(f"--max-faces: expected at least 1, but got {args.max_faces}.")
    estimator = make_estimator(args.method, camera, args.max_faces,
                               mesh_mirror=args.mesh_mirror, smoothing=not args.no_smoothing)
    annotator = _Annotator(args.annotate, len(sources)) if args.annotate else None
    frames = faces = 0
    with PoseCsvWriter(args.out) as writer:
        for k, source in enumerate(sources):
            estimator.reset()
            iterator: Any = source
            crowded: list[str] = []
            if source.is_video:
                iterator = bar(source, source.frame_count, source.name,
                               show=progress_choice(args))
            for index, t, image in iterator:
                poses = estimator.estimate(image, t if source.is_video else None)
                # an image of a folder is a source of its own: its path, frame 0, t 0
                path = None if source.is_video else source.frame_path(index)
                name, frame, when = (source.name, index, t) if path is None else (str(path), 0, 0.0)
                if estimator.more_faces:
                    crowded.append(f"{name} frame {index}" if source.is_video else name)
                writer.write(name, frame, when, poses)
                frames += 1
                faces += len(poses)
                if annotator is not None:
                    from withme.pose.draw import draw_poses

                    drawn = draw_poses(image, poses, estimator.camera_for(image))
                    annotator.add(k, source, index, drawn)
            if crowded:
                _warn_crowded(crowded, args.max_faces)
    if annotator is not None:
        annotator.close()
    if not args.quiet:
        print(summary([(frames, "frame"), (faces, "head pose")], args.out), file=sys.stderr)
    return 0


def _warn_crowded(where: list[str], max_faces: int) -> None:
    import warnings

    from withme.errors import WithmeWarning

    shown = ", ".join(where[:3]) + (f" and {len(where) - 3} more" if len(where) > 3 else "")
    warnings.warn(
        f"more faces than --max-faces {max_faces} in {shown}: only the {max_faces} "
        "best-fitting were kept (raise --max-faces to keep more)",
        WithmeWarning,
        stacklevel=2,
    )


class _Annotator:
    """Writes annotated frames: one video per video input, images otherwise."""

    def __init__(self, out: Path, n_sources: int) -> None:
        self.out = out
        self.n_sources = n_sources
        self._writer: Any = None
        self._writer_key: int | None = None

    def _video_path(self, k: int) -> Path:
        if self.out.suffix.lower() in (".mp4", ".avi", ".mov", ".mkv"):
            if self.n_sources == 1:
                return self.out
            return self.out.with_name(f"{self.out.stem}_{k}{self.out.suffix}")
        self.out.mkdir(parents=True, exist_ok=True)
        return self.out / f"annotated_{k}.mp4"

    def add(self, k: int, source: Any, index: int, image: Any) -> None:
        import cv2

        if source.is_video:
            if self._writer_key != k:
                self.close()
                from withme.io.files import make_folder
                from withme.io.video import VideoWriter

                path = self._video_path(k)
                make_folder(path.parent, "folder of the annotated video")
                self._writer = VideoWriter(path, float(source.fps))  # playable after a kill
                self._writer_key = k
            self._writer.write(image)
            return
        self.out.mkdir(parents=True, exist_ok=True)
        frame_path = source.frame_path(index)
        stem = frame_path.stem if frame_path is not None else f"frame_{index:05d}"
        path = self.out / f"{stem}.jpg"
        if not cv2.imwrite(str(path), image):
            raise OutputError(f"{path}: cannot write the annotated image.")

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
            self._writer_key = None
