"""The spellings of withme's table cells, one home for every table it writes
(docs/formats-tables.md).

Every cell a CSV reader (pandas, polars, a spreadsheet) takes as written: *other* (an
estimate, no target) is :data:`OTHER_TEXT`, *unknown* (no estimate) :data:`UNKNOWN_TEXT`,
no phase :data:`NO_PHASE_TEXT`, a person :func:`person_key` (``person_<id>``, in every table,
with or without a role), a person's role :func:`role_cell` (:data:`NO_ROLE_TEXT` for no
role), the targets in focus :func:`format_targets` (``a|b``); no label is
an empty cell, which readers would take for a missing value. Empty cells are undefined
numbers only. The readers also take the 0.1 spellings: an empty ``targets`` cell
(*other*), an empty phase, a bare person id (``1``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

#: *other*: an estimate of the focus, but no target.
OTHER_TEXT = "other"
#: *unknown*: no estimate (out of view, or lost).
UNKNOWN_TEXT = "?"
#: no phase active (known time without a phase).
NO_PHASE_TEXT = "-"
#: no role (a person whom no seat of the scene gave one, or not yet).
NO_ROLE_TEXT = "-"
#: the prefix of a person's key.
PERSON_PREFIX = "person_"
#: between the targets of a ``targets`` cell (``Robot|Tablet``).
TARGET_SEPARATOR = "|"


def person_key(person: int) -> str:
    """The key of tracker person ``person`` in every table: ``person_<id>``."""
    return f"{PERSON_PREFIX}{person}"


def is_person_key(text: str) -> bool:
    """Whether ``text`` is a person's key ``person_<id>`` (ASCII digits)."""
    digits = text[len(PERSON_PREFIX):]
    return text.startswith(PERSON_PREFIX) and digits.isascii() and digits.isdigit()


def person_id(cell: str) -> int:
    """The integer id of a person cell, ``person_<id>`` or a bare ``<id>`` (0.1);
    ``ValueError`` otherwise."""
    text = cell.strip()
    if text.startswith(PERSON_PREFIX):
        text = text[len(PERSON_PREFIX):]
    if not text.isascii() or not text.isdigit():
        raise ValueError(cell)
    return int(text)


def role_cell(role: str | None) -> str:
    """The ``role`` cell of a person's role (``None`` or ``""``: no role,
    :data:`NO_ROLE_TEXT`)."""
    return role if role else NO_ROLE_TEXT


def read_role_cell(cell: str) -> str | None:
    """The role of a ``role`` cell: ``None`` for no role (:data:`NO_ROLE_TEXT`, or empty)."""
    text = cell.strip()
    return None if text in ("", NO_ROLE_TEXT) else text


def subject_name(person: str, role: str | None) -> str:
    """The name the analyses give a person of a session's tables: their role when they have
    one (the name of their coding, ``[tiers.roles]``, and of them as a target), else their
    key ``person``."""
    return role if role else person


def key_and_role(name: str, key_of: Mapping[str, str]) -> tuple[str, str | None]:
    """The key and the role of a person named as the tables before the ``role`` column named
    them (the inverse of :func:`subject_name`): a key ``person_<id>`` is a person without a
    role; another name is a role, whose key ``key_of`` gives (a record's names, e.g.
    :func:`withme.io.record.keys_of_names`), else the name stays the key (0.1 wrote no record)."""
    if is_person_key(name):
        return name, None
    return key_of.get(name, name), name


def format_targets(targets: Iterable[str] | None) -> str:
    """The ``targets`` cell of the targets in focus, in the order given (``None``: unknown,
    :data:`UNKNOWN_TEXT`; none: other, :data:`OTHER_TEXT`), joined by
    :data:`TARGET_SEPARATOR`."""
    if targets is None:
        return UNKNOWN_TEXT
    return TARGET_SEPARATOR.join(targets) or OTHER_TEXT


def phase_cell(phase: str | None) -> str:
    """The ``phase`` cell of a phase name (``None`` or ``""``: no phase)."""
    return phase if phase else NO_PHASE_TEXT


def read_phase_cell(cell: str) -> str:
    """The phase of a cell: ``""`` for no phase (:data:`NO_PHASE_TEXT`, or empty as 0.1
    wrote it)."""
    text = cell.strip()
    return "" if text == NO_PHASE_TEXT else text
