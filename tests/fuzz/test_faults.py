"""Process faults: ``withme track``, ``attend`` and ``batch`` killed (SIGKILL) at a random
moment of a run, then checked.

After each kill: every input is as it was (hashes); no file is presented as whole while it is
half-written (:func:`fuzz.faults.check_folder`: a table or record is whole, as it is written
atomically; a log written row by row that does not end with its line end belongs to a folder
whose ``session.json`` says the run did not end, and its readers leave the torn line out);
``session.json`` is absent or says what happened (``"ended": null`` for a run cut off); no
process of the killed run is left (the batch's workers die with it). Then the same command
runs again and must end in a result or a clean error (``batch``: exit 0 or 1, no traceback),
resuming or redoing what the killed run left: the new folder's record is whole, the killed
run's folder (moved aside by ``track``) keeps its data and says it was killed, and no
temporary file of an atomic write that the kill cut off is left anywhere.

The kill time is drawn uniformly over the length of a whole run of the same command,
measured first (from the start of the process: an early kill lands in the imports, a late
one after the end, as in life). Each run is a real process; reruns are real processes too. The
commands' inputs and command lines are the recipes of :mod:`fuzz.faults`.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from fuzz.engine import TALLY, Tally, assert_no_findings, count, rng_for, run_one
from fuzz.faults import (
    Recipe,
    assert_result,
    check_folder,
    child_env,
    digest,
    live_group,
    recipes,
    whole_run,
)

pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")

#: Longer runs than the other fault kinds': a kill drawn in a whole run's time lands in its
#: work rather than its start-up (about 1.4 s of imports) more often (with 3000 pose rows,
#: about 37 % of the attend kills fell in the start-up; with 10000, 15 %)
KILL_INPUTS = {"video_frames": 40, "pose_rows": 10000}


def _killed_run(argv: list[str], after: float) -> str:
    """Start ``withme ARGV`` in a process group of its own, SIGKILL its first process
    ``after`` s later; check that the group is empty within 10 s (its workers die with it);
    its stderr."""
    proc = subprocess.Popen([sys.executable, "-m", "withme", *argv], env=child_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        try:
            proc.wait(after)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
            proc.wait(30)
        deadline = time.monotonic() + 10
        while live_group(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        left = live_group(proc.pid)
        assert not left, f"processes {left} of the killed run outlived it"
        return proc.stderr.read() if proc.stderr else ""
    finally:
        for pid in live_group(proc.pid):  # the run's own group only (it was started here)
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        if proc.stderr is not None:
            proc.stderr.close()


def _temporaries(root: Path) -> list[Path]:
    """The temporary files of withme's atomic writes under ``root`` (hidden, by name)."""
    from withme.io.files import temporary_owner

    return sorted(p for p in root.rglob(".*") if temporary_owner(p.name) is not None)


def fault_target(name: str, n: int, folder: Path, recipe: Recipe,
                 check: Callable[[Path, str], None]) -> Tally:
    """``n`` kills of the ``recipe``'s command at random moments, each on fresh inputs
    (in a folder of their own, writing into its ``out``), checked, then rerun and checked
    with ``check`` (given the folder and the rerun's stderr)."""
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    recipe.make(folder / "calibrate")
    took, done = whole_run(recipe.argv(folder / "calibrate", folder / "calibrate" / "out"))
    assert_result(done, recipe.codes)
    for k in range(n):
        run = folder / f"run{k}"
        inputs = recipe.make(run)
        before = digest(inputs)
        after = rng.uniform(0.0, took)

        def one(run: Path = run, after: float = after, before: dict[str, str] = before,
                inputs: list[Path] = inputs) -> None:
            err = _killed_run(recipe.argv(run, run / "out"), after)
            assert "Traceback" not in err, err[-2000:]
            assert digest(inputs) == before, "an input changed"
            check_folder(run)
            _, again = whole_run(recipe.argv(run, run / "out"))
            assert_result(again, recipe.codes)
            assert digest(inputs) == before, "an input changed on the rerun"
            check_folder(run)
            left = _temporaries(run)
            assert not left, f"temporary files of atomic writes outlived the rerun: {left}"
            check(run, again.stderr)

        found = len(tally.findings)
        run_one(tally, f"{name} #{k} (SIGKILL after {after:.2f} s of {took:.2f}; folder "
                f"{run})", one, limit=300)
        if len(tally.findings) == found:
            shutil.rmtree(run, ignore_errors=True)  # a finding keeps its folder
    return tally


def _check_session_done(folder: Path) -> None:
    record = json.loads((folder / "session.json").read_text(encoding="utf-8"))
    assert record["ended"] is not None and "status" not in record, folder


def test_track_killed(tmp_path: Path) -> None:
    def check(run: Path, err: str) -> None:
        _check_session_done(run / "out")
        for kept in run.glob("out.killed-*"):  # the killed run's folder, moved aside
            if (kept / "session.json").exists():
                record = json.loads((kept / "session.json").read_text(encoding="utf-8"))
                assert record["ended"] is None and record["status"] == "killed", kept
            assert "ended without closing this folder" in err

    assert_no_findings(fault_target("fault track", count(1), tmp_path,
                                    recipes(tmp_path, **KILL_INPUTS)["track"], check))


def test_attend_killed(tmp_path: Path) -> None:
    def check(run: Path, err: str) -> None:
        _check_session_done(run / "out")

    assert_no_findings(fault_target("fault attend", count(1), tmp_path,
                                    recipes(tmp_path, **KILL_INPUTS)["attend"], check))


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux's /proc")
def test_batch_killed(tmp_path: Path) -> None:
    def check(run: Path, err: str) -> None:
        from withme.io.stamps import read_stamp

        for name in ("a", "b"):
            stamp = read_stamp(run / "out" / "sessions" / name)
            assert stamp is not None and stamp.get("complete") is True, (name, err[-2000:])

    assert_no_findings(fault_target("fault batch", count(1), tmp_path,
                                    recipes(tmp_path, **KILL_INPUTS)["batch"], check))
