"""``withme track SOURCE --scene S --out DIR``: focus and with-me-ness, frame by frame."""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path
from typing import Any

from withme.defaults import DEFAULT_MAX_PEOPLE

DESCRIPTION = """\
Frame by frame, for every face (up to --max-people) with a stable person id: head pose,
the targets of the scene and the other people in the field of attention, and each person's
with-me-ness over the trailing window. Writes, flushed at every frame, DIR/pose.csv (the
columns of `withme pose` plus person), DIR/focus.csv (t,person,role,targets: the log `withme
analyze DIR` reads), DIR/probabilities.csv (t,person,role,target,p; the probabilistic
model) and DIR/withmeness.csv (t,person,role,phase,w,w_expected), plus DIR/phases.csv when
phases are given, and at the end DIR/session.json (the record of the run). A person is
person_<id> in every table; the role a seat of the scene gives them is the role column (-
for none).

Phases: --phases FILE (start,end,phase in seconds), or --phases - to read phase changes live
from stdin, one per line: `phase Story telling`, `phase` (no phase), or JSON
{"t": 12.3, "phase": "Story telling"} (t optional: default now; "phase": null = no phase).
"""


def add_parser(subparsers: Any) -> None:
    from withme.cli.attentionargs import (
        add_attention_arguments,
        add_field_arguments,
        add_study_arguments,
    )

    parser = subparsers.add_parser(
        "track",
        help="focus of attention and with-me-ness from a video, images or a camera",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("source", metavar="SOURCE",
                        help="video file, folder of images, or camera index (0, 1, ...)")
    add_study_arguments(parser, live_phases=True)
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    parser.add_argument("--annotate", type=Path, metavar="OUT.mp4",
                        help="write the annotated video (H.264, with the source's audio)")
    parser.add_argument("--overlay", choices=("minimal", "full"), default="minimal",
                        help="what the annotated video draws: 'minimal' = face boxes, cone "
                             "rims, labels, panel, map and legend; 'full' = also the face "
                             "landmarks, the head axes and the cone's spokes (default "
                             "minimal)")
    parser.add_argument("--json-lines", action="store_true",
                        help="one JSON object per frame on stdout")
    add_field_arguments(parser)
    add_attention_arguments(parser, eyes=True)
    parser.add_argument("--camera-info", type=Path, metavar="FILE",
                        help="OpenCV calibration or ROS camera_info YAML (default: 60-degree "
                        "horizontal field of view)")
    from withme.pose import methods

    parser.add_argument("--method", default=None, metavar="NAME",
                        help=f"head-pose method: {', '.join(methods())} (default: the first "
                        "that can run here, mesh where it can)")
    from withme.cli.common import add_mesh_mirror_option

    add_mesh_mirror_option(parser)
    parser.add_argument("--fps", type=float, default=None,
                        help="frame rate of a folder of images or a camera")
    parser.add_argument("--max-people", type=int, default=DEFAULT_MAX_PEOPLE, metavar="N",
                        help=f"faces followed at once (default {DEFAULT_MAX_PEOPLE})")
    parser.add_argument("--realtime", action="store_true",
                        help="play a video file at its own frame rate (so that phases sent "
                        "on stdin line up with video time)")
    show = parser.add_mutually_exclusive_group()
    show.add_argument("--show", dest="show", action="store_true", default=None,
                      help="live window (default: for a camera, when a display exists)")
    show.add_argument("--no-show", dest="show", action="store_false", help="no live window")
    from withme.cli.common import add_progress_options

    add_progress_options(parser, "no progress bar and no closing summary")
    from withme.cli.bagargs import add_bag_arguments
    from withme.cli.serveargs import add_serve_arguments

    add_bag_arguments(parser)
    add_serve_arguments(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.attention.cone import check_fov
    from withme.cli.attentionargs import attention_from_args, study_from_args
    from withme.cli.common import progress_choice
    from withme.data.phases import PhaseFeed
    from withme.errors import ConfigurationError
    from withme.io.camerafile import read_camera_info
    from withme.io.files import refuse_overwriting_inputs, same_path
    from withme.io.phasestream import feed_from_stream
    from withme.pipeline.outputs.session import SESSION_FILES
    from withme.pipeline.track import run_tracker
    from withme.pose import METHODS

    refuse_overwriting_inputs(
        [args.source, args.scene, args.config, args.phases, args.camera_info],
        [(args.out, "output folder"), (args.annotate, "annotated video"),
         (getattr(args, "bag_out", None), "bag"),
         *((args.out / n, f"session file {n}") for n in (*SESSION_FILES, "phases.csv"))],
    )
    if args.annotate is not None and same_path(args.annotate, args.out):
        raise ConfigurationError(
            f"{args.annotate}: --annotate is the output folder --out; give the "
            "annotated video a file name of its own."
        )
    check_fov(args.fov)
    if args.max_people < 1:
        raise ConfigurationError(f"Expected --max-people of at least 1, but got {args.max_people}.")
    if args.method is not None and args.method not in METHODS:
        raise ConfigurationError(
            f"Unknown head-pose method {args.method!r}; expected one of {', '.join(METHODS)}."
        )
    scene, config = study_from_args(args)
    camera = read_camera_info(args.camera_info) if args.camera_info else None
    phases: Any = None
    if args.phases == "-":
        if not _stdin_open():
            raise ConfigurationError(
                "--phases -: standard input is closed; send the phase changes "
                "on stdin, or give a --phases FILE."
            )
        phases = feed_from_stream(sys.stdin)
    elif args.phases is not None:
        phases = Path(args.phases)
    from withme.cli.bagargs import bag_input, bag_summary
    from withme.cli.serveargs import start_live_view

    if args.serve is not None and phases is None:
        phases = PhaseFeed()  # the page's buttons feed it
    source, camera, sinks = bag_input(args, scene, config, camera)
    from withme.fitting.check import SceneCheckSink

    attention = attention_from_args(args)
    checker = SceneCheckSink(scene, attention, camera, args.out)
    sinks = [*sinks, checker]
    live = start_live_view(args, scene, config, phases if isinstance(phases, PhaseFeed) else None,
                           args.out, args.fov, None if args.phases is None else str(args.phases))
    is_camera = args.source.isdigit()
    show = is_camera if args.show is None else args.show
    try:
        summary = run_tracker(
            source,
            scene,
            config,
            args.out,
            phases=phases,
            annotate=args.annotate,
            overlay=args.overlay,
            json_lines=sys.stdout if args.json_lines else None,
            fov=args.fov,
            use_size=not args.points,
            occlusion=args.occlusion,
            attention=attention,
            camera=camera,
            method=args.method,
            show=show,
            progress=progress_choice(args),
            fps=args.fps,
            max_people=args.max_people,
            mesh_mirror=args.mesh_mirror,
            realtime=args.realtime,
            sinks=[*sinks, *([live] if live is not None else [])],
        )
    finally:
        if live is not None and not live.ended:  # the run failed before its first frame
            live.close()
    if not args.quiet:
        print(format_summary(summary, args.out, args.annotate) + bag_summary(sinks),
              file=sys.stderr)
    from withme.cli.scene import report_check

    report_check(checker.check, args.quiet)
    return 0


def _stdin_open() -> bool:
    """Whether standard input exists (``<&-`` closes it: Python then has no ``sys.stdin``)."""
    if sys.stdin is None or sys.stdin.closed:
        return False
    try:
        os.fstat(sys.stdin.fileno())
    except (OSError, ValueError):
        return False
    return True


def format_summary(summary: Any, out: Path, annotate: Path | None = None) -> str:
    """One line: frames, faces, speed, persons and their last W."""
    ws = ", ".join(
        f"{name} {'undefined' if math.isnan(w) else f'{w:.2f}'}"
        for name, w in summary.last_w.items()
    )
    from withme.cli.common import count

    return (
        f"{count(summary.frames, 'frame')} ({summary.with_face} with a face, "
        f"{summary.fps:.1f} fps), {count(summary.persons, 'person')}, last W: {ws or '-'} "
        f"-> {out}"
        + (f", {annotate}" if annotate else "")
    )
