"""The per-person logs of ``withme track`` and ``withme attend``, written row by row.

Every row is flushed to the OS as it is written, so that a killed process loses nothing it
had written. The cells follow :mod:`withme.data.cells` (docs/formats-tables.md); rows come in
time order, one frame after the other.

* ``focus.csv``: ``t,person,role,targets``, one row per frame per person in view, plus a
  ``?`` row per known person out of view. ``t`` in seconds (4 decimals); ``person`` the
  person's key ``person_<id>`` (:func:`withme.data.cells.person_key`, with or without a
  role); ``role`` the role a seat of the scene gave them, from the row where their head
  first sat in it, ``-`` before that and without one; ``targets`` the targets in focus
  separated by
  ``|``, nearest the cone's axis first (study targets, and people the configuration does
  not know by their name ``person_<id>``); ``other`` = *other* (a face, no target); ``?``
  = *unknown* (the person is out of view). A person first seen after the run began has no
  row before that (read: unknown since the run's first row). withme 0.1 wrote *other* as an
  empty cell, a back-dated ``?`` row, and a ``probabilities`` column of packed ``name=p``
  pairs; the readers take those too, and the form written before the ``role`` column
  (``t,person,targets``, a person with a role named by the role).
* ``probabilities.csv`` (the probabilistic attention model only): ``t,person,role,target,p``, one
  row per frame, person in view and candidate target (``none`` = no target), the
  probabilities of one frame and person summing to 1.
* ``withmeness.csv``: ``t,person,role,phase,w,w_expected``, one row per frame per person as in
  ``focus.csv``; ``phase`` ``-`` for no phase; ``w`` the person's W over the trailing window,
  empty when undefined; ``w_expected`` the expected W from the probabilistic model's
  probabilities (:mod:`withme.withmeness.expected`), empty when undefined or for the other models.
* ``pose.csv``: the columns of ``withme pose`` plus ``person``, the person's key
  ``person_<id>`` (0.1 wrote the bare id); written by :class:`withme.io.posecsv.PoseCsvWriter`,
  the one writer of both.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from pathlib import Path

from withme._moved import renamed
from withme.data.cells import format_targets, phase_cell, role_cell
from withme.errors import WithmeWarning
from withme.io.files import CsvLog, read_text

FOCUS_HEADER = ("t", "person", "role", "targets")
PROBABILITIES_HEADER = ("t", "person", "role", "target", "p")
WITHMENESS_HEADER = ("t", "person", "role", "phase", "w", "w_expected")


class PersonFocusWriter(CsvLog):
    """``focus.csv`` rows ``t,person,role,targets``; :meth:`flush` after each frame. The
    probabilities given to :meth:`write` go to ``probabilities.csv`` beside it (made at the
    first, :class:`ProbabilitiesWriter`)."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, FOCUS_HEADER)
        self.probabilities: ProbabilitiesWriter | None = None

    def write(self, t: float, person: str, role: str | None, targets: Iterable[str] | None,
              probabilities: Mapping[str, float] | None = None) -> None:
        """One row: ``person`` the key, ``role`` the role (``None``: none)."""
        self._writer.writerow((f"{t:.4f}", person, role_cell(role), format_targets(targets)))
        self.rows += 1
        if probabilities:
            if self.probabilities is None:
                self.probabilities = ProbabilitiesWriter(self.path.with_name(PROBABILITIES_CSV))
            self.probabilities.write(t, person, role, probabilities)

    def flush(self) -> None:
        super().flush()
        if self.probabilities is not None:
            self.probabilities.flush()

    def close(self) -> None:
        super().close()
        if self.probabilities is not None:
            self.probabilities.close()


#: The file of the probabilistic model's probabilities, beside ``focus.csv``.
PROBABILITIES_CSV = "probabilities.csv"


class ProbabilitiesWriter(CsvLog):
    """``probabilities.csv`` rows ``t,person,role,target,p`` (4 decimals), one per target."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, PROBABILITIES_HEADER)

    def write(self, t: float, person: str, role: str | None,
              probabilities: Mapping[str, float]) -> None:
        cell, role_text = f"{t:.4f}", role_cell(role)
        self._writer.writerows((cell, person, role_text, name, f"{p:.4f}")
                               for name, p in probabilities.items())
        self.rows += len(probabilities)


class PersonWithmenessWriter(CsvLog):
    """``withmeness.csv`` rows ``t,person,role,phase,w,w_expected`` (numbers empty when NaN,
    ``-`` for no phase and no role)."""

    def __init__(self, path: str | Path) -> None:
        super().__init__(path, WITHMENESS_HEADER)

    def write(self, t: float, person: str, role: str | None, phase: str | None, w: float,
              w_expected: float = math.nan) -> None:
        cell = "" if math.isnan(w) else f"{w:.6f}"
        cell_e = "" if math.isnan(w_expected) else f"{w_expected:.6f}"
        self._writer.writerow((f"{t:.4f}", person, role_cell(role), phase_cell(phase), cell,
                               cell_e))
        self.rows += 1

def read_log_text(path: str | Path, what: str) -> str:
    """The text of a log that withme writes row by row (``focus.csv``, ``withmeness.csv``,
    ``pose.csv``; see :func:`read_text`), without a last line a killed run left half-written
    (:func:`drop_torn_line`)."""
    p = Path(path)
    return drop_torn_line(read_text(p, what), p)


def drop_torn_line(text: str, path: str | Path) -> str:
    """``text`` (a CSV log with a header) without its last line when that line is
    half-written: it has no line end (withme ends every row it writes with one, so a kill
    can only cut a row before its end) and either has fewer cells than the header (or an
    open quote), or the folder's ``session.json`` says the run that wrote it did not end
    (``"ended": null``, :mod:`withme.io.record`). The line is left out with a warning that
    names the file and the line. A last line without a line end that is whole (a file
    written by hand, or by another program) is kept."""
    import csv
    import warnings

    if not text or text.endswith(("\n", "\r")):
        return text
    head_end = text.find("\n")
    if head_end < 0:
        return text  # a header only: its reader says what is wrong with it
    start = text.rfind("\n") + 1
    try:
        header = next(csv.reader([text[:head_end].rstrip("\r")]), [])
    except csv.Error:  # a cell over the csv module's field limit (128 KiB)
        return text  # a header that is no CSV line: its reader says what is wrong with it
    try:
        cells = next(csv.reader([text[start:]], strict=True), [])
        short = len(cells) < len(header)
    except csv.Error:
        cells, short = [], True
    if short:
        reason = f"has {len(cells)} of the header's {len(header)} cells"
    elif run_ended(Path(path).parent) is False:
        reason = "the folder's session.json says its run did not end"
    else:
        return text
    line = text.count("\n") + 1
    warnings.warn(f"{path}:{line}: the last line has no line end and {reason}: it is taken "
                  "as half-written by a run that was cut off (killed?), and left out.",
                  WithmeWarning, stacklevel=3)
    return text[:start]


def run_ended(folder: str | Path) -> bool | None:
    """Whether the run that wrote ``folder`` ended, by its ``session.json``: ``False`` when
    the record says ``"ended": null`` (written so at the start of ``withme track`` and
    ``withme attend``, replaced by the whole record when they end), ``None`` without a
    readable record."""
    from withme.io.record import read_record

    record = read_record(folder)
    if record is None or "ended" not in record:
        return None
    return record["ended"] is not None



# withme 0.1's names that moved to another module (withme._moved)
__getattr__ = renamed(__name__, {
    "aflw_angles": "withme.geometry.transforms:aflw_angles",
})
