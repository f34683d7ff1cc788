"""``withme export-elan SESSION_DIR --video V --out S.eaf``: the command of
:mod:`withme.pipeline.export_elan` (whose docstring is the command's description)."""

from __future__ import annotations

import argparse
from pathlib import Path

from withme._moved import renamed


def _description() -> str | None:
    """What the command does: the library module's docstring, after its first line."""
    from withme.pipeline import export_elan

    doc = export_elan.__doc__
    return doc.split("\n\n", 1)[1] if doc else None


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export-elan",
        help="the robot's focus, phases and with-me-ness as ELAN tiers linked to the video",
        description=_description(),
    )
    p.add_argument("session", type=Path, metavar="SESSION_DIR", help="session folder")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--preset", help="built-in study configuration (e.g. hri2016)")
    group.add_argument("--config", type=Path, help="study configuration TOML file")
    p.add_argument("--video", type=Path, required=True, help="the session's video (linked)")
    p.add_argument("--out", type=Path, required=True, metavar="S.eaf", help="ELAN file")
    p.add_argument("--force", action="store_true", help="overwrite an existing --out")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.io.configfile import check_config
    from withme.io.files import refuse_overwriting_inputs

    config = check_config(args.preset if args.preset else args.config)
    from withme.pipeline.export_elan import export_elan

    refuse_overwriting_inputs([args.session, args.config, args.video],
                              [(args.out, "ELAN file")])
    path = export_elan(args.session, config, args.video, args.out, force=args.force)
    print(f"wrote {path}")
    return 0


# withme 0.1's names that moved to another module (withme._moved)
__getattr__ = renamed(__name__, {
    name: f"withme.pipeline.export_elan:{name}"
    for name in ("export_elan", "focus_tier_name", "focus_annotations",
                 "withmeness_annotations", "W_TIER")
})
