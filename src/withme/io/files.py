"""Small shared pieces of the adapters: reading a text file with a clear error, checking
where a writer will write before any work starts (never over or inside an input), writing
a whole file atomically (a temporary file renamed into place), strict numbers from text,
and the context-manager protocol of the incremental writers."""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from withme.errors import InputFileError, OutputError, WithmeError, WithmeWarning
from withme.errors import shorten as shorten  # re-exported: its home is withme.errors
from withme.errors import shorten_repr as shorten_repr


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path`` (a byte-order mark is dropped); ``what`` names the file in
    errors ("Phase file", ...)."""
    p = Path(path)
    try:
        if not p.is_file():
            raise InputFileError(f"{what} not found: {p}")
        data = p.read_bytes()
    except OSError as exc:
        reason = exc.strerror or exc
        raise InputFileError(f"Cannot read {what[0].lower() + what[1:]} {p}: {reason}") from None
    return decode_text(data, p)


#: Deepest nesting of tables and arrays a TOML file of withme may have (the parser recurses).
MAX_TOML_DEPTH = 32

#: Largest configuration or scene file read (bytes).
MAX_TOML_BYTES = 16 << 20


def load_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file as a dict: UTF-8 (a byte-order mark dropped), the line of a syntax or
    decoding error, and no nesting deeper than :data:`MAX_TOML_DEPTH` (which would make
    the parser recurse without bound)."""
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError:
        size = 0  # read_text says why
    if size > MAX_TOML_BYTES:
        raise InputFileError(
            f"{p}: {size:,} bytes is too large for a {what} (at most {MAX_TOML_BYTES:,})."
        )
    return parse_toml(read_text(p, what[0].upper() + what[1:]), p, what)


def parse_toml(text: str, path: str | Path, what: str) -> dict[str, Any]:
    """The TOML ``text`` of the file ``path`` (see :func:`load_toml`)."""
    import sys

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    p = Path(path)
    depth = _bracket_depth(text)
    if depth > MAX_TOML_DEPTH:
        raise InputFileError(
            f"{p}: arrays or inline tables nested {depth} deep; at most {MAX_TOML_DEPTH} "
            "are accepted."
        )
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(f"Invalid TOML in {what} {p}: {exc}") from None
    except (RecursionError, MemoryError):
        raise InputFileError(f"{p}: the TOML nests too deep to be read.") from None
    depth = _data_depth(data)
    if depth > MAX_TOML_DEPTH:  # dotted keys and table headers nest without brackets
        raise InputFileError(
            f"{p}: tables nested {depth} deep; at most {MAX_TOML_DEPTH} are accepted."
        )
    return data


def _data_depth(data: object) -> int:
    """How deep dicts and lists nest in ``data`` (without recursion)."""
    deepest = 0
    stack: list[tuple[object, int]] = [(data, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Iterable[object] = item.values()
        elif isinstance(item, list):
            children = item
        else:
            continue
        deepest = max(deepest, depth + 1)
        if deepest > MAX_TOML_DEPTH:
            return deepest
        stack.extend((child, depth + 1) for child in children)
    return deepest


def _bracket_depth(text: str) -> int:
    """An upper bound of the nesting of arrays and inline tables of a TOML text (brackets
    inside strings and comments count too: the bound is then only stricter than needed
    for texts that nest deeper than any withme file does)."""
    depth = deepest = 0
    for ch in text:
        if ch in "[{":
            depth += 1
            if depth > deepest:
                deepest = depth
        elif ch in "]}":
            depth = max(0, depth - 1)
    return deepest


def read_csv(path: str | Path, what: str) -> list[list[str]]:
    """The rows of a UTF-8 CSV file (see :func:`read_text`); a row the ``csv`` module
    refuses (a field over its size limit, a stray quote at the end) is an error naming
    the line."""
    p = Path(path)
    return parse_csv(read_text(p, what), p)


def parse_csv(text: str, path: str | Path, delimiter: str = ",") -> list[list[str]]:
    """The rows of the CSV ``text`` of the file ``path`` (see :func:`read_csv`; a NUL
    character is such a refused row on Python 3.10)."""
    import csv

    p = Path(path)
    reader = csv.reader(text.splitlines(), delimiter=delimiter)
    rows: list[list[str]] = []
    try:
        rows.extend(reader)
    except csv.Error as exc:
        raise InputFileError(f"{p}:{reader.line_num}: not a readable CSV row ({exc}).") from None
    return rows


def decode_text(data: bytes, path: str | Path) -> str:
    """UTF-8 text (a byte-order mark dropped); an error names the line and column of the
    first byte that is not UTF-8."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise InputFileError(
            f"{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at column {column})."
        ) from None


#: Longest path component most file systems take (bytes).
_NAME_MAX = 255


def check_output_file(path: str | Path, what: str) -> Path:
    """Check, before any work, that a file can be written at ``path``: not a folder, and
    its folder either exists (and is a writable folder) or can be made. Returns the path."""
    p = Path(path)
    if p.is_dir():
        raise InputFileError(f"{p}: the {what} must be a file, but a folder of that name exists.")
    if len(p.name.encode("utf-8", "surrogateescape")) > _NAME_MAX:
        raise InputFileError(f"{p}: the name of the {what} is longer than {_NAME_MAX} bytes.")
    _check_parent(p, what)
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{p}: the {what} exists and cannot be written (read-only).")
    return p


def check_output_folder(path: str | Path, what: str = "output folder") -> Path:
    """Check, before any work, that ``path`` is a writable folder or can be made one."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise InputFileError(f"{p}: the {what} exists and is not a folder.")
        if not os.access(p, os.W_OK | os.X_OK):
            raise OutputError(f"{p}: the {what} cannot be written (read-only).")
        return p
    _check_parent(p, what)
    return p


def _identity(path: Path) -> tuple[int, int] | None:
    """(device, inode) of an existing path (symlinks followed), None when it does not
    exist: two names of one file (a symlink, another letter case on a case-insensitive
    file system, a hard link) have the same identity."""
    try:
        st = path.stat()
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def refuse_overwriting_inputs(
    inputs: Iterable[str | Path | None],
    outputs: Iterable[tuple[str | Path | None, str]],
) -> None:
    """A WithmeError, before any work, when an output path is one of the ``inputs`` or lies
    inside an input folder. Examples: ``pose img.jpg --out img.jpg``, ``analyze S --out
    S``, ``track v.mp4 --annotate v.mp4``, ``attend ... --phases S/phases.csv --out S``.

    ``outputs`` are (path, what) pairs: every file and folder the command writes (``what``
    names it in the message). Paths are compared by identity (device and inode of the path,
    or of its nearest existing folder), so symlinks, ``..``, hard links and the letter case
    of case-insensitive file systems do not hide a match. Inputs that do not exist (a
    camera index, ``-``) are skipped. The message names both paths.
    """
    known: dict[tuple[int, int], Path] = {}
    for item in inputs:
        if item is None or str(item) in ("", "-"):
            continue
        ident = _identity(Path(item))
        if ident is not None:
            known.setdefault(ident, Path(item))
    if not known:
        return
    for out, what in outputs:
        if out is None:
            continue
        p = Path(out)
        ident = _identity(p)
        if ident in known:
            raise OutputError(
                f"{p}: the {what} is the input {known[ident]}; withme never writes over its "
                "inputs: give another output path."
            )
        # the nearest existing folder of the output, then its ancestors
        folder = Path(os.path.abspath(p)).parent
        while True:
            ident = _identity(folder)
            if ident in known:
                raise OutputError(
                    f"{p}: the {what} would be written inside the input {known[ident]}; "
                    "withme never writes into its inputs: give an output path outside it."
                )
            if folder == folder.parent:
                break
            folder = folder.parent


def same_path(a: str | Path, b: str | Path) -> bool:
    """Whether two paths name one place: the same file or folder when both exist (symlinks,
    letter case), else the same absolute path once resolved."""
    ia, ib = _identity(Path(a)), _identity(Path(b))
    if ia is not None and ib is not None:
        return ia == ib
    return Path(a).resolve() == Path(b).resolve()


def _temporary_name(p: Path) -> Path:
    """A hidden name beside ``p`` for its temporary file (:func:`_temporary_filename` of
    this process)."""
    return p.with_name(_temporary_filename(p.name, os.getpid()))


def _temporary_filename(name: str, pid: int) -> str:
    """The temporary file name of process ``pid`` for the file ``name``, hidden and keeping
    its suffix (writers such as OpenCV's choose the format by it): ``.NAME.PID.tmpSUFFIX``,
    or ``.withme.PID.tmpSUFFIX`` (the suffix cut to 32 characters) for a long name."""
    suffix = Path(name).suffix
    tmp = f".{name}.{pid}.tmp{suffix}"
    if len(tmp.encode("utf-8", "surrogateescape")) > _NAME_MAX:
        tmp = f".withme.{pid}.tmp{suffix[:32]}"
    return tmp


_TMP_PID = re.compile(r"\.([1-9][0-9]*)\.tmp")


def temporary_owner(name: str) -> int | None:
    """The pid in ``name`` when it is exactly a name :func:`_temporary_filename` gives (the
    temporary file of a process's atomic write), else None."""
    if not name.startswith("."):
        return None
    for m in _TMP_PID.finditer(name, 1):
        target, pid, suffix = name[1:m.start()], int(m.group(1)), name[m.end():]
        if target and _temporary_filename(target, pid) == name:
            return pid
        if target == "withme" and (suffix == "" or (  # a long name's (its name is not kept)
                suffix[0] == "." and 2 <= len(suffix) <= 32 and "." not in suffix[1:])):
            return pid
    return None


#: Folders (absolute) whose stale temporary files this process has looked for.
_SWEPT: set[str] = set()


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Remove from ``folder`` (not its subfolders) the temporary files of withme's atomic
    writes (:func:`temporary_owner`) whose process is gone (killed mid-write: the rename
    never came), once per folder in a process, with one warning naming them; the files
    removed. Never a live process's, never a name not exactly of that form; a file that
    cannot be listed or removed is left as it is (the write goes on)."""
    import warnings

    from withme.io.lock import pid_alive

    key = os.path.abspath(folder)
    if key in _SWEPT:
        return []
    _SWEPT.add(key)
    removed: list[Path] = []
    try:
        entries = list(os.scandir(key))
    except OSError:
        return []
    for entry in entries:
        pid = temporary_owner(entry.name)
        if pid is None or pid == os.getpid() or pid_alive(pid):
            continue
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            os.unlink(entry.path)
        except OSError:
            continue
        removed.append(Path(entry.path))
    if removed:
        names = ", ".join(sorted(p.name for p in removed)[:10])
        more = f" and {len(removed) - 10} more" if len(removed) > 10 else ""
        pids = ", ".join(str(q) for q in sorted({temporary_owner(p.name) or 0 for p in removed}))
        warnings.warn(f"{key}: removed {len(removed)} temporary file(s) of withme runs that "
                      f"ended mid-write (pid {pids}, no longer running): {names}{more}",
                      WithmeWarning, stacklevel=3)
    return removed


@contextmanager
def atomic_path(path: str | Path, what: str = "file") -> Iterator[Path]:
    """``with atomic_path(out) as tmp:`` write the whole file at ``tmp``; when the block
    ends without an error, ``tmp`` replaces ``out`` in one rename (same folder, so the
    same file system). Any error (a full disk, a kill before the rename) leaves the old
    ``out`` or none, never a truncated one; the temporary file is removed (and that of a
    run killed before its rename, by the next write into the folder:
    :func:`remove_stale_temporaries`). An ``OSError`` becomes a WithmeError naming ``out``
    (``what`` names it: "summary table")."""
    p = Path(path)
    tmp = _temporary_name(p)
    remove_stale_temporaries(p.parent)  # of runs killed mid-write, this folder's first write
    try:
        yield tmp
        os.replace(tmp, p)
    except OSError as exc:
        _remove_quietly(tmp)
        raise OutputError(f"{p}: cannot write the {what} ({exc.strerror or exc}).") from None
    except BaseException:
        _remove_quietly(tmp)
        raise


@contextmanager
def atomic_open(path: str | Path, what: str = "file", binary: bool = False, *,
                durable: bool = True) -> Iterator[IO[Any]]:
    """``with atomic_open(out, "summary table") as f:`` an open file (UTF-8 text with
    ``newline=""``, or binary) written through :func:`atomic_path`; flushed and synced to
    disk before the rename, so that a full disk is seen here and not after.
    ``durable=False`` skips the sync (only flushed): the replace stays atomic (a reader
    sees the old file or the new one, never a torn one), but after a power cut the file
    may be empty or old, and a full disk may go unseen until the system writes it back.
    For a file rewritten often that only a live run reads (a worker's progress file)."""
    with atomic_path(path, what) as tmp:
        f: IO[Any]
        f = tmp.open("wb") if binary else tmp.open("w", encoding="utf-8", newline="")
        try:
            yield f
            f.flush()
            if durable:
                os.fsync(f.fileno())
        finally:
            f.close()


def write_text_atomic(path: str | Path, text: str, what: str = "file", *,
                      durable: bool = True) -> Path:
    """Write ``text`` (UTF-8) as the whole of ``path``, atomically (:func:`atomic_open`;
    ``durable=False``: without syncing it to disk, see there)."""
    with atomic_open(path, what, durable=durable) as f:
        f.write(text)
    return Path(path)


def _remove_quietly(p: Path) -> None:
    try:
        p.unlink()
    except OSError:
        pass


def _check_parent(p: Path, what: str) -> None:
    """The nearest existing ancestor of ``p`` must be a writable folder."""
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        raise OutputError(f"{p}: cannot create the {what}: {parent} is a file, not a folder.")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{p}: cannot create the {what}: {parent} is read-only.")


#: Most ticks a session grid may have: 20 million (int64 arrays of 160 MB; 23 days at
#: 0.1 s, 5.5 h at 1 ms). Checked before the grid is allocated.
MAX_GRID_TICKS = 20_000_000


def check_grid(n: int, tick: float, where: str) -> None:
    """A WithmeError when a session grid of ``n`` ticks of ``tick`` s would be too large."""
    if n > MAX_GRID_TICKS:
        raise InputFileError(
            f"{where}: the session would need {n:,} ticks of {tick:g} s ({n * tick:.0f} s), "
            f"more than the {MAX_GRID_TICKS:,} withme holds in memory; use a longer tick."
        )


_DECIMAL = re.compile(r"[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?", re.ASCII)


def parse_seconds(text: str) -> float:
    """A decimal number of seconds from a text field: ASCII digits only (no ``1_000``, no
    digits of other scripts, no ``nan``/``inf``), finite. NaN when it is not such a number."""
    field = text.strip()
    if not _DECIMAL.fullmatch(field):
        return math.nan
    value = float(field)
    return value if math.isfinite(value) else math.nan


def make_folder(path: str | Path, what: str = "output folder") -> Path:
    """Create ``path`` (and its parents) if needed; a clear error if that is impossible."""
    p = check_output_folder(path, what)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{p}: cannot create the {what} ({exc.strerror or exc}).") from None
    return p


class ClosingWriter:
    """``with Writer(...) as w:`` closes ``w`` at the end; subclasses define ``close``."""

    def close(self) -> None:  # pragma: no cover - always overridden
        raise NotImplementedError

    def __enter__(self) -> Any:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


class CsvLog(ClosingWriter):
    """A CSV file written row by row (UTF-8, a LF at the end of each line), its header
    first: the base of the logs of ``withme pose``, ``track`` and ``attend``. :meth:`flush`
    hands the rows to the OS (a killed process loses nothing flushed); every error names the
    file."""

    def __init__(self, path: str | Path, header: Iterable[str]) -> None:
        import csv

        self.path = Path(path)
        try:
            self._file: IO[str] = self.path.open("w", encoding="utf-8", newline="")
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write the CSV file ({exc.strerror}).") from None
        self._writer = csv.writer(self._file, lineterminator="\n")
        self._writer.writerow(tuple(header))
        self._file.flush()
        self.rows = 0

    def write_rows(self, rows: Iterable[Iterable[str]]) -> None:
        """Many rows of cells already formatted (as the ``write`` methods format them)."""
        try:
            self._writer.writerows(rows)
            self._file.flush()
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self._file.flush()
        except OSError as exc:  # a full disk: the error names the file
            raise self._failed(exc) from None

    def _failed(self, exc: OSError) -> WithmeError:
        return WithmeError(f"{self.path}: cannot write the CSV file ({exc.strerror or exc}).")

    def close(self) -> None:
        if not self._file.closed:
            try:
                self._file.flush()
            except OSError as exc:
                raise self._failed(exc) from None
            finally:
                try:
                    self._file.close()
                except OSError:
                    pass


class RowsLeftOut(WithmeWarning):
    """The one warning of a reader that left rows of a file out (:class:`RowTally`);
    ``counts`` says how many it kept and left out, and why (for ``session.json``)."""

    counts: dict[str, Any]


class RowTally:
    """What a reader kept of a file and what it left out, and why: ``keep()`` per row
    kept, ``drop(reason, line)`` per row left out, then ``report()``: one
    :class:`RowsLeftOut` warning when any row was left out, naming the file, the counts
    per reason and the first lines of each ("pose table p.csv: 812 rows kept, 188 left out:
    188 with success = 0 (OpenFace tracked no face), lines 2, 3, 4, 5, 6, ...").
    ``what`` names the file ("pose table"). Blank lines are not rows."""

    def __init__(self, path: str | Path, what: str) -> None:
        self.path = Path(path)
        self.what = what
        self.kept = 0
        self.dropped: dict[str, list[int]] = {}

    def keep(self, n: int = 1) -> None:
        self.kept += n

    def drop(self, reason: str, line: int) -> None:
        self.dropped.setdefault(reason, []).append(line)

    @property
    def left_out(self) -> int:
        return sum(len(lines) for lines in self.dropped.values())

    def counts(self) -> dict[str, Any]:
        """``{"file", "what", "kept", "left_out": {reason: rows}}``."""
        return {"file": str(self.path), "what": self.what, "kept": self.kept,
                "left_out": {reason: len(lines) for reason, lines in self.dropped.items()}}

    def report(self) -> None:
        """The one warning, when a row was left out (else nothing)."""
        import warnings

        if not self.dropped:
            return
        parts = []
        for reason, lines in self.dropped.items():
            shown = ", ".join(str(n) for n in lines[:5]) + (", ..." if len(lines) > 5 else "")
            parts.append(f"{len(lines):,} {reason} (line{'s' if len(lines) > 1 else ''} "
                         f"{shown})")
        warning = RowsLeftOut(f"{self.what} {self.path}: {self.kept:,} rows kept, "
                              f"{self.left_out:,} left out: {'; '.join(parts)}.")
        warning.counts = self.counts()
        warnings.warn(warning, stacklevel=3)


@contextmanager
def left_out_counts() -> Iterator[list[dict[str, Any]]]:
    """``with left_out_counts() as counts:`` the :meth:`RowTally.counts` of every reader
    that left rows out in the block (its warning is shown as usual): for ``session.json``'s
    ``left_out``."""
    import warnings

    counts: list[dict[str, Any]] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RowsLeftOut)
        yield counts
    for w in caught:
        if isinstance(w.message, RowsLeftOut):
            counts.append(w.message.counts)
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)

