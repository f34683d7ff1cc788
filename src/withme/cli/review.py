"""``withme review DIR``: a recorded session on one time line under its video."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

DESCRIPTION = """\
A page with the session's video and, on one time axis under it, each person's estimated
focus (DIR/focus.csv), the manual coding where one is given (--coding: an ELAN .eaf file,
a BORIS export, or a frame,t,person,vfoa CSV), the phases (DIR/phases.csv), W
(DIR/withmeness.csv) and the disagreements between estimate and coding, marked. Clicking
the time line seeks the video; playing it moves a cursor; keys n / p step to the next /
previous disagreement. --out PAGE.html writes one self-contained file (the video referenced
beside it) that opens without a server; --serve [HOST:]PORT serves it (Ctrl-C stops).
The video: --video, else the first video file in DIR, else the source of DIR/pose.csv.
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    from withme.cli.serveargs import add_serve_arguments

    p = sub.add_parser("review", help="a recorded session and its coding under its video, "
                       "in a browser", description=DESCRIPTION,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("folder", type=Path, metavar="DIR", help="the session folder (withme track)")
    p.add_argument("--video", type=Path, metavar="V", help="the session's video")
    p.add_argument("--coding", type=Path, metavar="C", help="a manual coding of the session")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--preset", help="built-in study configuration (labels of the coding)")
    group.add_argument("--config", type=Path, help="study configuration TOML file")
    p.add_argument("--tier", help="ELAN tier of the coding (default: the tiers named like the "
                   "persons, else the configuration's focus tier)")
    p.add_argument("--person", help="the person an ELAN tier codes (when the session has several)")
    out = p.add_mutually_exclusive_group(required=True)
    out.add_argument("--out", type=Path, metavar="PAGE.html", help="write the page to a file")
    add_serve_arguments(p, alerts=False, group=out)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.cli.serveargs import serve_settings_of
    from withme.errors import InputFileError
    from withme.io.configfile import check_config
    from withme.web.review import find_video, review_data, write_review_page

    if not args.folder.is_dir():
        raise InputFileError(f"{args.folder}: no such session folder.")
    settings = serve_settings_of(args)
    config = check_config(args.preset or args.config) if (args.preset or args.config) else None
    video = args.video if args.video is not None else find_video(args.folder)
    if video is not None and not video.is_file():
        raise InputFileError(f"{video}: no such video file.")
    data = review_data(args.folder, args.coding, config, tier=args.tier, person=args.person)
    if settings is None:
        page = write_review_page(data, args.out, video)
        print(f"wrote {page}" + (f" (video: {video})" if video else " (no video)"),
              file=sys.stderr)
        return 0
    from withme.web.review import review_app
    from withme.web.server import BackgroundServer

    server = BackgroundServer(review_app(data, args.folder, video), settings).start()
    print(f"review: {server.url}", file=sys.stderr, flush=True)
    if settings.generated:
        print(f"review: generated token {settings.token} (give --token to choose one)",
              file=sys.stderr, flush=True)
    try:
        import time

        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0
