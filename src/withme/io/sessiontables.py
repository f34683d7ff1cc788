"""A session folder's tables as pandas DataFrames, for a notebook: :func:`read_session`.

``withme track`` and ``withme attend`` write a session folder (formats in
:mod:`withme.io.tracklogs` and docs/formats-tables.md); :func:`read_session` reads it into a
:class:`SessionTables`, in the current table convention whichever withme wrote it (0.1's
forms are converted: *other* spelled ``other``, the back-dated ``?`` rows left out, the
packed probabilities unpacked, ``person`` keys ``person_<id>`` in the pose table, no phase
``-``; and the form written before the ``role`` column, which named a person with a role by
the role: the key is found in ``session.json``, the role goes to its column).
:func:`withme.pipeline.track.run_tracker` and :func:`withme.pipeline.attend.attend` results
give the same object (their ``tables()``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from withme.data.cells import NO_ROLE_TEXT
from withme.errors import InputFileError

if TYPE_CHECKING:
    import pandas as pd

#: The columns that say whose row it is, and when: the merge keys of the tables.
KEYS = ["t", "person", "role"]


@dataclass
class SessionTables:
    """The tables of one session folder (DataFrames; an absent file is an empty frame).

    * ``poses``: ``pose.csv`` (one row per frame and face; ``person`` ``person_<id>``).
    * ``focus``: ``focus.csv``, ``t, person, role, targets`` (``person`` the key
      ``person_<id>``, ``role`` ``-`` for none; ``other``, ``?`` = unknown).
    * ``probabilities``: one row per ``t, person, role``, one column ``p_<target>`` per
      candidate target (``p_none`` = no target); NaN where a target was not a candidate then.
    * ``withmeness``: ``withmeness.csv``, ``t, person, role, phase, w, w_expected``.
    * ``phases``: ``phases.csv``, ``start, end, phase`` (``-`` = no phase).
    * ``record``: ``session.json`` as a dict (empty without one).
    """

    folder: Path
    poses: pd.DataFrame
    focus: pd.DataFrame
    probabilities: pd.DataFrame
    withmeness: pd.DataFrame
    phases: pd.DataFrame
    record: dict[str, Any] = field(default_factory=dict)

    @property
    def persons(self) -> list[str]:
        """The persons of ``focus.csv``, in order of appearance."""
        return list(dict.fromkeys(self.focus["person"].tolist())) if len(self.focus) else []

    @property
    def roles(self) -> dict[str, str]:
        """Person key -> their role, for the persons who have one."""
        if not len(self.focus):
            return {}
        given = self.focus[self.focus["role"] != NO_ROLE_TEXT]
        return dict(zip(given["person"], given["role"], strict=True))

    def person(self, name: str) -> pd.DataFrame:
        """One person's focus and W on the rows of ``focus.csv``, by key (``person_1``) or
        role (``Child``): ``t, role, targets, phase, w, w_expected`` (and ``p_<target>``
        with the probabilistic model)."""
        import pandas as pd

        focus = self.focus[(self.focus["person"] == name) | (self.focus["role"] == name)]
        if focus.empty:
            raise InputFileError(
                f"{self.folder}: no person {name!r} in focus.csv (persons: "
                f"{', '.join(self.persons) or 'none'})."
            )
        out = focus.merge(self.withmeness, on=KEYS, how="left")
        if len(self.probabilities):
            out = out.merge(self.probabilities, on=KEYS, how="left")
        return pd.DataFrame(out.drop(columns=["person"]).reset_index(drop=True))


def _csv(path: Path, dtype: dict[str, Any] | None = None) -> pd.DataFrame:
    """A table of the folder (a half-written last line of a killed run left out, with a
    warning: :func:`withme.io.files.read_log_text`); empty when the file is absent."""
    import io

    import pandas as pd

    from withme.io.tracklogs import read_log_text

    if not path.is_file():
        return pd.DataFrame()
    text = read_log_text(path, "Session table")
    try:
        return pd.read_csv(io.StringIO(text), dtype=dtype, keep_default_na=False,
                           na_values=[""])
    except (ValueError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path}: cannot read the table ({exc}).") from None


def _labels(df: pd.DataFrame, columns: tuple[str, ...], empty: str) -> None:
    """Label columns as strings; an empty cell (0.1's spelling) becomes ``empty``."""
    for c in columns:
        if c in df.columns:
            df[c] = df[c].fillna(empty).astype(str)


def read_session(folder: str | Path) -> SessionTables:
    """The tables of a session folder of ``withme track`` or ``withme attend``."""
    import pandas as pd

    from withme.data.cells import NO_PHASE_TEXT, OTHER_TEXT, person_id, person_key
    from withme.io.focustable import parse_probabilities

    root = Path(folder)
    if not (root / "focus.csv").is_file():
        raise InputFileError(f"{root}: not a session folder (no focus.csv).")
    text = {"person": str, "role": str, "targets": str, "phase": str, "target": str,
            "source": str}
    poses = _csv(root / "pose.csv", {"source": str, "person": str})
    if "person" in poses.columns:
        keys = []
        for line, cell in enumerate(poses["person"].astype(str), start=2):
            try:
                keys.append(person_key(person_id(cell)))
            except ValueError:
                raise InputFileError(
                    f"{root / 'pose.csv'}:{line}: 'person' is not a person "
                    f"(person_<id> or an integer id): {cell!r}"
                ) from None
        poses["person"] = keys
    record = _record(root)
    focus = _with_roles(_csv(root / "focus.csv", text), record)
    _labels(focus, ("targets",), OTHER_TEXT)
    packed = focus.pop("probabilities") if "probabilities" in focus.columns else None
    if len(focus):
        # 0.1 back-dated a '?' row to the run's start for a person first seen later: the
        # reader's rule (unknown before a person's first row) says the same, so it goes
        # (they are the rows whose time goes back in file order)
        backdated = focus["t"] < focus["t"].cummax().shift(fill_value=-math.inf)
        focus = focus[~backdated].reset_index(drop=True)
        if packed is not None:
            packed = packed[~backdated.to_numpy()].reset_index(drop=True)
    if packed is not None:
        rows = [{"t": t, "person": p, "role": r, **{f"p_{k}": v for k, v in probs.items()}}
                for t, p, r, cell in zip(focus["t"], focus["person"], focus["role"],
                                         packed.fillna(""), strict=True)
                if (probs := parse_probabilities(str(cell)))]
        probabilities = pd.DataFrame(rows)
    else:
        long = _with_roles(_csv(root / "probabilities.csv", text), record)
        if long.empty:
            probabilities = pd.DataFrame()
        else:  # wide, in the order of focus.csv's rows (the targets in order of appearance)
            wide = long.pivot_table(index=KEYS, columns="target", values="p", sort=False)
            wide = wide[list(dict.fromkeys(long["target"]))].add_prefix("p_").reset_index()
            wide.columns.name = None
            probabilities = focus[KEYS].merge(wide, on=KEYS)
    withmeness = _with_roles(_csv(root / "withmeness.csv", text), record)
    _labels(withmeness, ("phase",), NO_PHASE_TEXT)
    phases = _csv(root / "phases.csv", {"phase": str})
    _labels(phases, ("phase",), NO_PHASE_TEXT)
    return SessionTables(root, poses, focus, probabilities, withmeness, phases, record)


def _record(root: Path) -> dict[str, Any]:
    """The folder's ``session.json`` (empty without one)."""
    if not (root / "session.json").is_file():
        return {}
    try:
        record = json.loads((root / "session.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputFileError(f"{root / 'session.json'}: cannot read the record ({exc}).") from None
    return record if isinstance(record, dict) else {}


def _with_roles(df: pd.DataFrame, record: dict[str, Any]) -> pd.DataFrame:
    """A per-person table with its ``person`` (key) and ``role`` columns, the role right
    after the person. A table written before the ``role`` column named a person with a
    role by the role: their key is the one ``session.json`` gives that name (else the name
    stays, with no key to map it to), and the name is their role."""
    from withme.data.cells import key_and_role, role_cell
    from withme.io.record import keys_of_names

    if "person" not in df.columns:
        return df
    _labels(df, ("person",), "")
    if "role" in df.columns:
        _labels(df, ("role",), NO_ROLE_TEXT)
        return df
    key_of = keys_of_names(record)
    split = [key_and_role(n, key_of) for n in df["person"].tolist()]
    df["person"] = [key for key, _ in split]
    df.insert(list(df.columns).index("person") + 1, "role", [role_cell(r) for _, r in split])
    return df


def tables_of_attend(result: Any) -> SessionTables:
    """The tables of an :class:`withme.pipeline.attend.AttendResult` (in memory, as ``withme
    attend``
    would write them; no poses, phases or record)."""
    import pandas as pd

    from withme.data.cells import format_targets, phase_cell, role_cell

    t = result.t.tolist()
    keys, roles = result.keys, [role_cell(r) for r in result.roles]
    focus = pd.DataFrame({"t": t, "person": keys, "role": roles,
                          "targets": [format_targets(x) for x in result.targets]})
    w_expected = (result.w_expected.tolist() if result.w_expected is not None
                  else [math.nan] * len(t))
    withmeness = pd.DataFrame({"t": t, "person": keys, "role": roles,
                               "phase": [phase_cell(p) for p in result.phases],
                               "w": result.w.tolist(), "w_expected": w_expected})
    rows = [{"t": a, "person": b, "role": r, **{f"p_{k}": v for k, v in probs.items()}}
            for a, b, r, probs in zip(t, keys, roles, result.probabilities or [],
                                      strict=False)
            if probs]
    return SessionTables(Path("."), pd.DataFrame(), focus, pd.DataFrame(rows), withmeness,
                         pd.DataFrame())
