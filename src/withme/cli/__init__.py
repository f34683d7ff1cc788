"""The ``withme`` command line: thin commands over the public functions.

Each sub-command lives in its own module of this package, with ``add_parser(subparsers)``
and ``run(args) -> int``. Every :class:`~withme.errors.WithmeError` becomes
``error: <message>`` on stderr and exit status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Sequence

from withme._version import __version__
from withme.errors import WithmeError, WithmeWarning

#: Sub-command name -> module (imported only when that command runs).
COMMANDS: dict[str, str] = {
    "agree": "withme.cli.agree",
    "analyze": "withme.cli.analyze",
    "attend": "withme.cli.attend",
    "batch": "withme.cli.batch",
    "demo": "withme.cli.demo",
    "evaluate-focus": "withme.cli.evaluate_focus",
    "export-elan": "withme.cli.export_elan",
    "pose": "withme.cli.pose",
    "review": "withme.cli.review",
    "ros": "withme.cli.ros",
    "ros-play": "withme.cli.rosplay",
    "scene": "withme.cli.scene",
    "track": "withme.cli.track",
}


def _format_warning(
    message: Warning | str,
    category: type[Warning],
    filename: str,
    lineno: int,
    line: str | None = None,
) -> str:
    if issubclass(category, WithmeWarning):
        return f"warning: {message}\n"
    return f"warning: {category.__name__}: {message}\n"


def describe_os_error(exc: OSError) -> str:
    """``FILE: reason`` of an operating-system error (the file it names, when it does)."""
    reason = exc.strerror or str(exc) or type(exc).__name__
    return f"{exc.filename}: {reason}" if exc.filename else f"{reason}"


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser of every command, or of command ``only`` alone when it is one (so that a
    run imports the module of its own command only: ``withme pose`` pulls in SciPy's
    spatial module at parser time, which would cost every other command 0.3 s)."""
    parser = argparse.ArgumentParser(
        prog="withme",
        description="Focus of attention and with-me-ness for human-robot interaction.",
    )
    parser.add_argument("--version", action="version", version=f"withme {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module_name in COMMANDS.items():
        if only in COMMANDS and name != only:
            continue
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name == module_name:
                continue  # command not part of this build
            raise
        module.add_parser(sub)
    from withme.cli.common import HelpFormatter

    for command in sub.choices.values():  # one help layout for every command
        command.formatter_class = HelpFormatter
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``withme`` command."""
    from withme.cli import console

    warnings.formatwarning = _format_warning
    console.install_warning_printer()  # a warning never glues onto a progress bar
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv[0] if argv else None)
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        with console.terminate_as_interrupt():  # SIGTERM / SIGHUP stop a run like Ctrl-C
            return int(args.run(args))
    except WithmeError as exc:
        console.say(f"error: {exc}")
        return 2
    except KeyboardInterrupt as exc:
        return console.exit_status_of_interrupt(exc)
    except BrokenPipeError:  # `withme ... | head`: the reader went away, nothing is wrong
        from withme.io.pipe import silence_stdout

        silence_stdout()
        return 0
    except OSError as exc:  # a full disk, a folder turned read-only mid-run: no traceback
        print(f"error: {describe_os_error(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
