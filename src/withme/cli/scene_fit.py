"""``withme scene fit POSES.csv --scene S --out FITTED.toml``: fit the scene's attention to data."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

DESCRIPTION = """\
Fit, per person and target, the offset (pan, tilt; degrees) by which the person's
estimated gaze misses the target when they look at it, to a table of head poses (withme's
pose.csv), and write the scene with them: a scene file that `withme attend/track/ros
--scene FITTED.toml` uses as it is (the adaptive model starts from the fitted offsets and
goes on learning; eyehead and probabilistic keep them as they are).

With --coding (an ELAN .eaf tier, a BORIS tabular export, a frame,t,person,vfoa CSV or a
t,person,targets focus table) the offsets and each person's tolerance are fitted to the
coded frames (those before --fit-until S, when given; the rest are held out and scored).
Without it, the offsets are fitted without labels, by EM over the model's states (the
targets and no target). The report gives, per person, the offsets with their standard
errors and, with a coding, the agreement before (the scene as written, the default model)
and after (the fitted scene, the default model), per coded target. The fitted file records
its inputs (paths, sizes, SHA-256) and settings.
"""


def add_parser(subparsers: Any) -> None:
    from withme.defaults import DEFAULT_MIN_FRAMES

    p = subparsers.add_parser(
        "fit", help="fit each person's gaze to a pose table (and a coding): a fitted scene",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    from withme.cli.attentionargs import add_study_arguments

    p.add_argument("poses", type=Path, metavar="POSES.csv", help="withme's pose table")
    add_study_arguments(p, phases=False)
    p.add_argument("--coding", type=Path, metavar="CODING",
                   help="manual coding: .eaf, BORIS export, frame,t,person,vfoa or "
                        "t,person,targets (default: an unsupervised fit)")
    p.add_argument("--tier", help="ELAN tier of the coding (default: the configuration's)")
    p.add_argument("--person", help="the person an ELAN tier codes (e.g. person_1)")
    p.add_argument("--fit-until", type=float, metavar="S",
                   help="fit on the frames coded before S seconds; score the rest")
    p.add_argument("--min-frames", type=int, default=DEFAULT_MIN_FRAMES, metavar="N",
                   help="fewest coded frames a coded target needs (default %(default)s)")
    p.add_argument("--out", required=True, type=Path, metavar="FITTED.toml",
                   help="the fitted scene file to write")
    p.add_argument("--force", action="store_true", help="replace FITTED.toml if it exists")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    import datetime
    import shlex

    from withme._version import __version__
    from withme.cli.attentionargs import study_from_args
    from withme.errors import ConfigurationError, InputFileError, OutputError
    from withme.fitting.fit import coded_codes, fit_supervised, fit_unsupervised, person_samples
    from withme.io.files import refuse_overwriting_inputs
    from withme.io.fittedscene import file_record, fitted_text, scene_text, write_fitted_scene
    from withme.io.posetable import read_pose_table
    from withme.pipeline.online import default_config

    out: Path = args.out
    refuse_overwriting_inputs([args.poses, args.coding, args.scene, args.config],
                              [(out, "fitted scene")])
    if out.exists() and not args.force:
        raise OutputError(f"{out}: exists; give --force to replace it, or another --out")
    if out.is_dir():
        raise ConfigurationError(f"{out}: is a folder; --out names the fitted scene file")
    if args.min_frames < 1:
        raise ConfigurationError(f"Expected --min-frames of at least 1, but got {args.min_frames}.")
    if args.fit_until is not None and not (math.isfinite(args.fit_until) and
                                           args.fit_until > 0):
        raise ConfigurationError(
            f"Expected --fit-until in seconds above 0, but got {args.fit_until}."
        )
    scene, config = study_from_args(args)
    config = config or default_config(scene)
    text, scene_file = scene_text(args.scene)
    table = read_pose_table(args.poses)
    if not len(table):
        raise InputFileError(f"{args.poses}: the pose table has no rows.")
    samples = person_samples(table, scene, config)
    where = f"{args.poses}: "
    fits: dict[str, Any] = {}
    scored: dict[str, Any] = {}
    if args.coding is not None:
        from withme.io.coding import read_coding

        coding = read_coding(args.coding, args.tier, args.person, config.focus_tier)
        codes = coded_codes(samples, coding, config, fit_until=args.fit_until)
        for name, (train, rest) in codes.items():
            fits[name] = fit_supervised(samples[name], train, None, f"{args.coding}: ",
                                        args.min_frames, config.targets)
            scored[name] = (train, rest)
    else:
        for name, s in samples.items():
            fits[name] = fit_unsupervised(s, None, where)
    record: dict[str, Any] = {
        "withme": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": shlex.join(["withme", *sys.argv[1:]]) if sys.argv[1:] else "withme scene fit",
        "method": "coding" if args.coding is not None else "unsupervised",
        "scene": (file_record(scene_file) if scene_file is not None
                  else {"builtin": str(args.scene)}),
        "poses": file_record(Path(args.poses)),
    }
    if args.coding is not None:
        record["coding"] = {**file_record(Path(args.coding)), "kind": coding.kind,
                            **({"tier": args.tier} if args.tier else {}),
                            **({"person": args.person} if args.person else {})}
        record["settings"] = {"min_frames": args.min_frames,
                              **({"fit_until": args.fit_until}
                                 if args.fit_until is not None else {})}
    base = scene_file.parent if scene_file is not None else None
    if base is not None and "trajectory" in text and base.resolve() != out.parent.resolve():
        raise ConfigurationError(
            f"{out}: the scene has trajectory files relative to {base}; write "
            "the fitted scene in that folder"
        )
    write_fitted_scene(out, fitted_text(text, fits, record), base)
    _report(samples, fits, scored, scene, config)
    print(f"wrote {out}", file=sys.stderr)
    return 0


def _report(samples: Any, fits: Any, scored: Any, scene: Any, config: Any) -> None:
    """Per person: the line, and with a coding the agreement before and after (fitted
    part, held-out part, per coded target)."""
    from withme.attention.models import AttentionSettings
    from withme.data.timeline import UNKNOWN
    from withme.evaluation.frames import category_name
    from withme.fitting.fit import focus_codes

    default = AttentionSettings()
    for name, fit in fits.items():
        g = fit.gaze
        tol = "" if g.tolerance is None else f", tolerance {g.tolerance:g} deg"
        em = f", {fit.iterations} EM iterations" if fit.iterations else ""
        print(f"{name}{tol}{em}:")
        for target, (pan, tilt) in g.offsets.items():
            sd = fit.offset_sd[target]
            print(f"  {target}: offset pan {pan:+.1f} +- {sd[0]:.1f}, tilt {tilt:+.1f} +- "
                  f"{sd[1]:.1f} deg ({fit.frames[target]:.0f} frames, "
                  f"{g.seconds[target]:.1f} s)")
        if name not in scored:
            continue
        s = samples[name]
        before = focus_codes(s, None, default)
        after = focus_codes(s, fit.gaze, default)
        for part, coded in zip(("fitted part", "held out"), scored[name], strict=True):
            mask = coded != UNKNOWN
            if not mask.any():
                continue
            b = float((before[mask] == coded[mask]).mean())
            a = float((after[mask] == coded[mask]).mean())
            per = []
            for c in sorted({int(x) for x in coded[mask]}):
                m = mask & (coded == c)
                per.append(f"{category_name(c, config.targets)} {int(m.sum())}: "
                           f"{(before[m] == c).mean():.3f} -> {(after[m] == c).mean():.3f}")
            print(f"  {part}: {int(mask.sum())} frames, agreement {b:.3f} -> {a:.3f} "
                  f"({'; '.join(per)})")
