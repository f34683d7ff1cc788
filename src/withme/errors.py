"""Exceptions and warnings of withme.

Every problem with user input is a :class:`WithmeError` (a ``ValueError``), whose message
names the parameter or file, what was expected, what came, and where (``file:line`` or a
time). The command line turns it into ``error: ...`` and a non-zero exit, without a traceback.
"""

from __future__ import annotations

from collections.abc import Sequence


class WithmeError(ValueError):
    """Invalid input: a bad parameter, a malformed file, an inconsistent session."""


class WithmeWarning(UserWarning):
    """Something worth knowing that does not stop the computation (e.g. unknown labels)."""


def collect(problems: Sequence[str], context: str, limit: int = 20) -> WithmeError:
    """One error that lists every problem found in ``context`` (at most ``limit`` shown)."""
    shown = list(problems[:limit])
    more = len(problems) - len(shown)
    lines = "\n  ".join(shown)
    tail = f"\n  ... and {more} more" if more > 0 else ""
    noun = "problem" if len(problems) == 1 else "problems"
    return WithmeError(f"{context}: {len(problems)} {noun}:\n  {lines}{tail}")


def last_line(exc: BaseException) -> str:
    """The last line of an exception's message (a native library's own words: OpenCV puts
    them after its source location), or the exception's type when the message is empty."""
    text = str(exc).strip()
    return text.splitlines()[-1] if text else type(exc).__name__


def require_module(module: str, extra: str) -> None:
    """Raise a clear error if an optional dependency is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise WithmeError(
            f"This feature needs the Python module '{module}', which is not installed. "
            f"Install it with: pip install 'withme[{extra}]'"
        )


def shorten(text: str, limit: int = 60) -> str:
    """``repr`` of a piece of user text, cut to about ``limit`` characters (a 2 MB label
    must not make a 2 MB message)."""
    if len(text) <= limit:
        return repr(text)
    return repr(text[:limit]) + f"... ({len(text):,} characters)"


def shorten_repr(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to about ``limit`` characters (a value of any type)."""
    text = repr(value)
    return text if len(text) <= limit else text[:limit] + f"... ({len(text):,} characters)"
