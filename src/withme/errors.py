"""Exceptions and warnings of withme.

Every problem with user input is a :class:`WithmeError` (a ``ValueError``), whose message
names the parameter or file, what was expected, what came, and where (``file:line`` or a
time). The command line turns it into ``error: ...`` and a non-zero exit, without a traceback.

Its subclasses tell the kinds apart, for a caller (and ``withme batch``) that must act on the
kind rather than read the message:

* :class:`InputFileError`: a recorded input cannot be read as what it should be (a video, a
  pose table, a focus log, a coding, a bag, a session folder): missing, malformed or
  inconsistent; the message names the file and the place;
* :class:`ConfigurationError`: a setting is wrong (a command-line option, a study
  configuration, a scene, a camera calibration, a model's parameters, a manifest);
* :class:`BackendUnavailable`: a part withme needs is not installed or cannot run here (a
  pose backend's package, rospy, Cyclone DDS, the live view's server); the message says what
  to install;
* :class:`OutputError`: an output cannot be written where asked (it would overwrite an
  input, another run holds the folder).

A :class:`WithmeError` that is none of these (an inconsistency found while computing) stays
a plain :class:`WithmeError`. Catching :class:`WithmeError` catches them all, as before.
"""

from __future__ import annotations

from collections.abc import Sequence


class WithmeError(ValueError):
    """Invalid input: a bad parameter, a malformed file, an inconsistent session."""


class InputFileError(WithmeError):
    """A recorded input (video, images, pose table, focus log, coding, bag, session folder)
    that is missing, malformed or inconsistent."""


class ConfigurationError(WithmeError):
    """A wrong setting: an option, a study configuration, a scene, a camera calibration, a
    model's parameters, a study manifest."""


class BackendUnavailable(WithmeError):
    """A part withme needs that is not installed or cannot run here (the message says what
    to install)."""


class OutputError(WithmeError):
    """An output that cannot be written where asked (it would overwrite an input; another
    run holds the folder)."""


#: The kinds of error, by the name that ``withme batch`` writes for a failed session.
ERROR_KINDS: dict[str, type[WithmeError]] = {
    "input": InputFileError,
    "configuration": ConfigurationError,
    "backend": BackendUnavailable,
    "output": OutputError,
}


def error_kind(exc: BaseException) -> str:
    """The kind of an error, as :data:`ERROR_KINDS` names it: ``"input"``, ``"configuration"``,
    ``"backend"``, ``"output"``; ``"error"`` for any other :class:`WithmeError`, ``"crash"``
    for an exception that is not withme's (a bug)."""
    for name, cls in ERROR_KINDS.items():
        if isinstance(exc, cls):
            return name
    return "error" if isinstance(exc, WithmeError) else "crash"


class WithmeWarning(UserWarning):
    """Something worth knowing that does not stop the computation (e.g. unknown labels)."""


def collect(problems: Sequence[str], context: str, limit: int = 20,
            kind: type[WithmeError] = WithmeError) -> WithmeError:
    """One error (of class ``kind``) that lists every problem found in ``context`` (at most
    ``limit`` shown)."""
    shown = list(problems[:limit])
    more = len(problems) - len(shown)
    lines = "\n  ".join(shown)
    tail = f"\n  ... and {more} more" if more > 0 else ""
    noun = "problem" if len(problems) == 1 else "problems"
    return kind(f"{context}: {len(problems)} {noun}:\n  {lines}{tail}")


def last_line(exc: BaseException) -> str:
    """The last line of an exception's message (a native library's own words: OpenCV puts
    them after its source location), or the exception's type when the message is empty."""
    text = str(exc).strip()
    return text.splitlines()[-1] if text else type(exc).__name__


def require_module(module: str, extra: str) -> None:
    """Raise a clear error if an optional dependency is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise BackendUnavailable(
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
