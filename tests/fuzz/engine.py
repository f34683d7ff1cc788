"""The fuzz engine: mutations of real inputs, a time bound per run, and the tally.

A run passes when it ends in a result or in a :class:`~withme.errors.WithmeError` (for a
command: exit 0, or exit 2 with exactly one ``error:`` line), within
:data:`TIME_LIMIT` seconds and without a numpy ``RuntimeWarning``. Anything else is a
finding: the test fails listing them, each with the input written to a file.

Environment: ``WITHME_FUZZ_SEED`` (an integer, or ``random``; default 11),
``WITHME_FUZZ_SCALE`` (multiplies every count; default 1, ``make fuzz`` uses 20),
``WITHME_FUZZ_TIMEOUT`` (seconds per run; default 20).
"""

from __future__ import annotations

import contextlib
import io
import os
import random
import re
import signal
import traceback
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from withme.errors import WithmeError

_seed_text = os.environ.get("WITHME_FUZZ_SEED", "11")
SEED: int = random.SystemRandom().randrange(10**9) if _seed_text == "random" else int(_seed_text)
SCALE: float = float(os.environ.get("WITHME_FUZZ_SCALE", "1"))
TIME_LIMIT: float = float(os.environ.get("WITHME_FUZZ_TIMEOUT", "20"))


def count(n: int) -> int:
    """``n`` runs, scaled by ``WITHME_FUZZ_SCALE``."""
    return max(1, round(n * SCALE))


def rng_for(name: str) -> random.Random:
    """A generator for one target, from the suite's seed and the target's name."""
    return random.Random(f"{SEED}:{name}")


@dataclass
class Tally:
    inputs: int = 0
    results: int = 0
    errors: int = 0
    findings: list[str] = field(default_factory=list)


#: Target name -> its tally (printed at the end of the session by tests/conftest.py).
TALLY: dict[str, Tally] = {}


class FuzzTimeout(BaseException):
    """A run took longer than :data:`TIME_LIMIT` (a BaseException: no ``except Exception``
    of the code under test can swallow it)."""


@contextlib.contextmanager
def time_bound(seconds: float):  # type: ignore[no-untyped-def]
    """Raise FuzzTimeout in the main thread after ``seconds`` (SIGALRM)."""

    def expire(signum: int, frame: Any) -> None:
        raise FuzzTimeout(f"no result within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run_one(tally: Tally, label: str, call: Callable[[], Any], keep: Path | None = None,
            limit: float | None = None) -> None:
    """Run ``call`` once and tally how it ended; ``keep`` names the input for a finding;
    ``limit``: the time bound (s) of this run, if not :data:`TIME_LIMIT` (a run of several
    processes)."""
    tally.inputs += 1
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            warnings.simplefilter("error", RuntimeWarning)  # numpy warnings must not leak
            with time_bound(TIME_LIMIT if limit is None else limit):
                outcome = call()
    except WithmeError:
        tally.errors += 1
        return
    except (Exception, FuzzTimeout) as exc:  # a finding
        where = "".join(traceback.format_exception(exc)[-3:]).strip()
        kept = f" (input kept in {keep})" if keep is not None else ""
        message = str(exc) if len(str(exc)) < 300 else str(exc)[:300] + "..."
        where = where if len(where) < 1500 else where[:700] + " ... " + where[-700:]
        tally.findings.append(f"{label}: {type(exc).__name__}: {message}{kept}\n    {where}")
        return
    if isinstance(outcome, str) and outcome == "error":
        tally.errors += 1
    else:
        tally.results += 1


def run_cli(argv: Sequence[str]) -> str:
    """``withme ARGV`` in this process: "ok" (exit 0) or "error" (exit 2 with exactly one
    ``error:`` line); anything else raises AssertionError (a finding)."""
    from withme.cli import main

    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(list(argv))
    text = err.getvalue()
    errors = [line for line in text.splitlines() if line.startswith("error:")]
    if code == 0 and not errors and "Traceback" not in text:
        return "ok"
    if code == 2 and len(errors) == 1 and "Traceback" not in text:
        return "error"
    raise AssertionError(f"exit {code}, stderr: {text[-1500:]!r}")


# -- mutations ---------------------------------------------------------------------------
HUGE = [b"1e308", b"-1e308", b"100000000000000000000000000000", b"nan", b"inf", b"-inf",
        b"-1", b"0", b"-0", b"1_000", "١٢".encode(), "３".encode(), b"1e-9", b"true", b"false",
        b"9" * 400, b"0x7f", b"1e30", b"4294967296", b"2147483648", b"-9223372036854775809",
        b"0.0000000001", b"1e-400", b"+5", b"", b"\"\""]
INSERTS = [b"\x00", b"\xef\xbb\xbf", b"\xff\xfe", b"\r", b"\r\n", b'"', b",", b":", b"\n", b"\t",
           b"x" * 100_000, b"\xe9", b"\xc3", b"|", b"?", b"#", b"=", b"[", b"]", b"{", b"}",
           b"<", b">", b"&amp;", b"&#0;", b"'", b"\\", b"\xf0\x9f\x98\x80", b"\x1b[2J"]
WORDS = [b"robot", b"tablet", b"lost_track", b"other", b"Robot", b"Tablet", b"phase", b"targets",
         b"camera", b"Attention focus", b"Robot state", b"Presentation", b"Break", b"world",
         b"table", b"start", b"end", b"t", b"person", b"data", b"rows", b"cols", b"dt",
         b"TIME_SLOT_REF1", b"ANNOTATION_REF", b"ts1", b"a1", b"parent", b"position", b"label",
         b"", b"..", b"/etc/passwd", b"*", b"**", b"-"]
_NUMBER = re.compile(rb"-?\d+(\.\d+)?([eE][+-]?\d+)?")
_WORD = re.compile(rb"[A-Za-z_][A-Za-z_ ]*")


def _lines(data: bytes) -> list[bytes]:
    return data.splitlines(keepends=True) or [data]


def flip_bits(rng: random.Random, data: bytes) -> bytes:
    if not data:
        return b"\x00"
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(out))
        out[i] ^= 1 << rng.randrange(8)
    return bytes(out)


def truncate(rng: random.Random, data: bytes) -> bytes:
    return data[: rng.randrange(len(data) + 1)]


def duplicate_lines(rng: random.Random, data: bytes) -> bytes:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    j = min(len(lines), i + rng.randint(1, 4))
    times = rng.choice([1, 2, 50, 1000])
    return b"".join(lines[:j] + lines[i:j] * times + lines[j:])


def delete_lines(rng: random.Random, data: bytes) -> bytes:
    lines = _lines(data)
    i = rng.randrange(len(lines))
    return b"".join(lines[:i] + lines[i + rng.randint(1, 3):])


def swap_lines(rng: random.Random, data: bytes) -> bytes:
    lines = _lines(data)
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]
    return b"".join(lines)


def huge_number(rng: random.Random, data: bytes) -> bytes:
    spans = [m.span() for m in _NUMBER.finditer(data)]
    if not spans:
        return data + rng.choice(HUGE)
    a, b = rng.choice(spans)
    return data[:a] + rng.choice(HUGE) + data[b:]


def deep_nesting(rng: random.Random, data: bytes) -> bytes:
    k = rng.choice([40, 1000, 50_000])
    opener, closer = rng.choice([(b"[", b"]"), (b"{a=", b"}"), (b"<x>", b"</x>"),
                                 (b"- ", b""), (b"(", b")")])
    at = rng.randrange(len(data) + 1)
    return data[:at] + opener * k + closer * k + data[at:]


def insert_bytes(rng: random.Random, data: bytes) -> bytes:
    at = rng.randrange(len(data) + 1)
    return data[:at] + rng.choice(INSERTS) + data[at:]


def replace_word(rng: random.Random, data: bytes) -> bytes:
    spans = [m.span() for m in _WORD.finditer(data)]
    if not spans:
        return data
    a, b = rng.choice(spans)
    return data[:a] + rng.choice(WORDS) + data[b:]


MUTATIONS: list[Callable[[random.Random, bytes], bytes]] = [
    flip_bits, truncate, duplicate_lines, delete_lines, swap_lines, huge_number, deep_nesting,
    insert_bytes, replace_word,
]
#: For binary formats (images, videos): byte-level mutations only.
BINARY_MUTATIONS: list[Callable[[random.Random, bytes], bytes]] = [flip_bits, truncate,
                                                                   insert_bytes, huge_number]


def mutate(rng: random.Random, data: bytes, binary: bool = False) -> tuple[bytes, str]:
    """``data`` with one to three mutations; the bytes and the names of the mutations."""
    ops = BINARY_MUTATIONS if binary else MUTATIONS
    names = []
    for _ in range(rng.choice([1, 1, 1, 2, 3])):
        op = rng.choice(ops)
        data = op(rng, data)[:MAX_INPUT]
        names.append(op.__name__)
    return data, "+".join(names)


#: Longest generated input (bytes): stacked duplications could otherwise reach 100s of MB.
MAX_INPUT = 4 << 20


def fuzz_target(name: str, seeds: Sequence[bytes], read: Callable[[Path], Any], n: int,
                folder: Path, suffix: str, binary: bool = False,
                setup: Callable[[Path], None] | None = None) -> Tally:
    """``n`` mutated copies of the seeds, each read with ``read(path)``; the tally."""
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    folder.mkdir(parents=True, exist_ok=True)
    if setup is not None:
        setup(folder)
    path = folder / f"input{suffix}"
    for k in range(n):
        seed = rng.randrange(len(seeds))
        data, ops = mutate(rng, seeds[seed], binary)
        path.write_bytes(data)
        keep = folder / f"finding_{k}{suffix}"
        before = len(tally.findings)
        run_one(tally, f"{name} #{k} (seed input {seed}, {ops})", lambda: read(path), keep)
        if len(tally.findings) > before:
            keep.write_bytes(data)
    return tally


def assert_no_findings(tally: Tally) -> None:
    shown = "\n".join(tally.findings[:10])
    more = f"\n... and {len(tally.findings) - 10} more" if len(tally.findings) > 10 else ""
    assert not tally.findings, (
        f"{len(tally.findings)} of {tally.inputs} runs ended in neither a result nor a "
        f"WithmeError (WITHME_FUZZ_SEED={SEED}):\n{shown}{more}"
    )
