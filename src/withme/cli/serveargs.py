"""The ``--serve`` options of ``withme track`` and ``withme ros`` (the live view), and of
``withme review``: the address, the token and the pages' alert settings."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any


def add_serve_arguments(parser: argparse.ArgumentParser, alerts: bool = True,
                        group: Any = None) -> None:
    """``--serve [HOST:]PORT`` (in ``group`` when given: a mutually exclusive one) and
    ``--token``; with ``alerts``, the live view's ``--alert-below`` and ``--alert-after``."""
    from withme.web.livestate import AlertSettings

    (group or parser).add_argument("--serve", metavar="[HOST:]PORT",
                        help="serve the page in a browser on this address (host 127.0.0.1 "
                        "unless given; port 0: any free one, printed)")
    parser.add_argument("--token", metavar="TOKEN",
                        help="the token every request must carry (?token=TOKEN); needed for "
                        "an address that is not loopback (generated and printed if not given)")
    if alerts:
        d = AlertSettings()
        parser.add_argument("--alert-below", type=float, default=d.below, metavar="W",
                            help=f"live view: alert when a person's W stays below W "
                            f"(default {d.below}; the page can change it)")
        parser.add_argument("--alert-after", type=float, default=d.after, metavar="S",
                            help=f"... for S seconds of run time (default {d.after:g})")


def serve_settings_of(args: argparse.Namespace) -> Any:
    """The :class:`~withme.web.safety.ServeSettings` of ``--serve``/``--token``, or ``None``
    without ``--serve`` (``--token`` alone is an error)."""
    from withme.errors import ConfigurationError
    from withme.web.safety import serve_settings

    if args.serve is None:
        if args.token is not None:
            raise ConfigurationError("--token needs --serve.")
        return None
    from withme.web.server import require_live

    require_live()
    return serve_settings(args.serve, args.token)


def start_live_view(args: argparse.Namespace, scene: Any, config: Any, feed: Any,
                    out_dir: str | Path | None, fov: float, phases_from: str | None = None
                    ) -> Any:
    """The live view of ``--serve`` (a started :class:`~withme.web.livestate.LiveView`
    sink, its server stopped when the run ends), or ``None`` without ``--serve``.
    ``config``: the run's (``None``: the scene's default); ``feed``: the run's phase feed
    (``None``: phases from the file ``phases_from``, no buttons)."""
    settings = serve_settings_of(args)
    if settings is None:
        return None
    from withme.pipeline.online import default_config
    from withme.web.liveapp import serve_live
    from withme.web.livestate import AlertSettings, LiveView

    view = LiveView(scene, config if config is not None else default_config(scene), feed=feed,
                    out_dir=out_dir, fov=fov,
                    alerts=AlertSettings(args.alert_below, args.alert_after),
                    phases_from=phases_from)
    serve_live(view, settings)
    return view
