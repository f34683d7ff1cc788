"""``withme export-elan SESSION_DIR --video V --out S.eaf``: the robot's estimate as ELAN tiers.

Writes the robot's focus (after the gaze-shift filter, one tier per person when the log has
several), the phases and the robot's sliding with-me-ness as tiers of an ELAN 3.0 file
linked to the video, so that a coder sees them beside it. The focus tier takes the name of
the configuration's coding tier (the tier of the person's role with ``[tiers.roles]``), so
that the file, put into the session folder, reads as a coding that agrees 100 % with the
robot's log: ``withme analyze`` then gives the same with-me-ness as on the source session.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from withme._moved import renamed


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "export-elan",
        help="the robot's focus, phases and with-me-ness as ELAN tiers linked to the video",
        description=__doc__.split("\n\n", 1)[1] if __doc__ else None,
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
