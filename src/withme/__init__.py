"""withme: real-time focus of attention and with-me-ness for human-robot interaction.

Implements and extends Lemaignan et al., *From Real-time Attention Assessment to
With-me-ness in Human-Robot Interaction* (HRI 2016).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from withme import _moved
from withme._version import __version__
from withme.errors import WithmeError, WithmeWarning

_moved.install()  # the import paths of withme 0.1 keep working (withme._moved)

if TYPE_CHECKING:
    from withme.io.sessiontables import SessionTables


__all__ = ["WithmeError", "WithmeWarning", "__version__", "read_session"]


def read_session(folder: Any) -> SessionTables:
    """A session folder's tables as pandas DataFrames: :func:`withme.io.sessiontables.read_session`
    (imported on first use: ``import withme`` stays light)."""
    from withme.io.sessiontables import read_session as read

    return read(folder)
