"""The options shared by the commands that compute a focus: the field of attention
(``track``, ``attend``, ``batch``, ``ros``), the study (``track``, ``attend``) and the
attention models (``track``, ``attend``)."""

from __future__ import annotations

import argparse
from typing import Any

from withme.defaults import DEFAULT_FOV


def add_study_arguments(parser: argparse.ArgumentParser, live_phases: bool = False,
                        phases: bool = True) -> None:
    """``--scene`` (required), ``--preset`` or ``--config``, and with ``phases``
    ``--phases`` (a path; with ``live_phases`` also ``-``, phase changes on stdin, as
    ``withme track`` takes)."""
    from pathlib import Path

    parser.add_argument("--scene", required=True, metavar="FILE|NAME",
                        help="scene TOML file or built-in scene name (hri2016)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--preset", metavar="NAME", help="built-in study configuration")
    group.add_argument("--config", type=Path, metavar="FILE", help="study configuration TOML")
    if not phases:
        return
    if live_phases:
        parser.add_argument("--phases", metavar="FILE|-",
                            help="phases CSV (start,end,phase, seconds), or - for live changes "
                            "on stdin")
    else:
        parser.add_argument("--phases", type=Path, metavar="FILE",
                            help="phases CSV (start,end,phase, seconds)")


def study_from_args(args: argparse.Namespace) -> tuple[Any, Any]:
    """``(scene, configuration or None)`` of ``--scene`` and ``--preset`` / ``--config``;
    the ``--tolerance`` names, where the command has them, checked against the scene (see
    :func:`check_tolerance_names`)."""
    from withme.io.configfile import load_study

    scene, config, _ = load_study(args.scene, args.preset, args.config)
    if getattr(args, "tolerance", None):
        check_tolerance_names(args, scene)
    return scene, config


def add_field_arguments(parser: argparse.ArgumentParser, defaults: bool = True) -> None:
    """``--fov``, ``--points``, ``--occlusion``: the field of attention (see
    withme.attention.cone). ``defaults=False`` leaves them None when not given (the ROS node
    then reads its parameters)."""
    parser.add_argument("--fov", type=float, default=DEFAULT_FOV if defaults else None,
                        metavar="DEG", help="aperture of the field of attention "
                        f"(default {DEFAULT_FOV:g} degrees)")
    flag: dict[str, Any] = ({"action": "store_true"} if defaults
                            else {"action": "store_const", "const": True})
    parser.add_argument("--points", **flag,
                        help="targets are points (the paper): ignore their sizes")
    parser.add_argument("--occlusion", **flag,
                        help="a target hidden behind a nearer sized target is not in focus")


def add_attention_arguments(parser: argparse.ArgumentParser, eyes: bool = False) -> None:
    """``--attention`` and the parameters of the models (see withme.attention.models);
    ``eyes``: also ``--eyes`` (for commands that run the face mesh on images)."""
    from withme.attention.registry import model_names
    from withme.defaults import DEFAULT_ATTENTION, DEFAULT_DWELL

    parser.add_argument("--attention", choices=model_names(), default=DEFAULT_ATTENTION,
                        help="attention model: 'paper' = the paper's cone exactly; 'eyehead' "
                        "= a cone about the gaze of an eye-head model; 'probabilistic' = "
                        "probabilities per target over time; 'adaptive' = 'probabilistic' "
                        "with each person's eye-head mapping learnt online from their own "
                        "head poses (default %(default)s)")
    parser.add_argument("--tolerance", action="append", default=[], metavar="[NAME=]DEG",
                        help="eyehead/probabilistic: the angle by which the gaze may miss a "
                        "target (default: half the --fov); NAME=DEG for one target (by name "
                        "or label); repeatable")
    parser.add_argument("--dwell", type=float, default=DEFAULT_DWELL, metavar="S",
                        help="probabilistic: mean duration of a focus episode "
                        "(default %(default)s s)")
    parser.add_argument("--prior-weight", type=float, default=1.0, metavar="W",
                        help="probabilistic: prior weight of the targets the phase expects "
                        "(default 1: no prior)")
    if eyes:
        parser.add_argument("--eyes", action="store_true",
                            help="eyehead/probabilistic: turn the gaze with the eyes where the "
                            "iris can be trusted (face mesh with iris points; method mesh; "
                            "see docs/attention.md, 'Eye gaze'; default: off, the head alone)")


def check_tolerance_names(args: argparse.Namespace, scene: Any) -> None:
    """A warning for each ``--tolerance NAME=DEG`` whose NAME is no target nor label of
    the scene (a typo such as ``Robto`` would else be ignored without a word): it can then
    only apply to a person of that name."""
    import warnings

    from withme.errors import WithmeWarning, shorten

    known = {*scene.targets, *scene.labels}
    for item in args.tolerance:
        name, sep, _ = str(item).rpartition("=")
        if sep and name.strip() not in known:
            warnings.warn(
                f"--tolerance {shorten(name.strip())}: no target or label of the scene is "
                f"named so (targets: {', '.join(scene.targets)}); it applies only to a "
                "person of that name, if one is seen", WithmeWarning, stacklevel=2)


def attention_from_args(args: argparse.Namespace) -> Any:
    """The :class:`~withme.attention.models.AttentionSettings` of the options."""
    from withme.attention.models import AttentionSettings
    from withme.errors import ConfigurationError

    default: float | None = None
    per_target: dict[str, float] = {}
    for item in args.tolerance:
        name, sep, value = str(item).rpartition("=")
        try:
            degrees = float(value)
        except ValueError:
            raise ConfigurationError(
                f"Expected --tolerance DEG or NAME=DEG, but got {item!r}."
            ) from None
        if sep:
            per_target[name.strip()] = degrees
        else:
            default = degrees
    return AttentionSettings(args.attention, fov=args.fov, use_size=not args.points,
                             occlusion=args.occlusion, tolerance=default,
                             tolerances=per_target, dwell=args.dwell,
                             prior_weight=args.prior_weight,
                             eyes=bool(getattr(args, "eyes", False)))
