"""The other process faults: a stopping signal (SIGTERM, SIGINT, SIGHUP) at a random moment,
a disk that fills up at a random point of a run, and two runs on one ``--out`` started a
random time apart; each on ``track``, ``attend``, ``analyze``, ``export-elan`` or
``batch`` (drawn).

What must hold after each fault, besides what :func:`fuzz.faults.check_folder` checks
(nothing half-written presented as whole):

* **a signal**: the run ends within 30 s with the shell's status for the signal (or 0 when
  it had finished), its last line saying so, no traceback, no process of it left, every
  input as it was; the same command run again ends in a result;
* **a full disk** (a tmpfs of a random size, mounted when the suite runs as root): exit 0,
  or exit 2 with one ``error:`` line that says the disk is full (``batch``: or 1 with the
  session named in ``failures.csv``), no traceback, no temporary file left, every input as
  it was; a run it stopped, run again with room on the disk, ends in a result;
* **two runs on one** ``--out``: each ends in a result or refuses in one ``error:`` line
  (the folder is in use), at least one ends in a result, and the folder is whole.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path

import pytest

import hardening as h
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


def _temporaries(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if ".tmp" in p.name]


def _faults(name: str, root: Path, one: Callable[[random.Random, str, Recipe, Path, float], str]
            ) -> Tally:
    """``count(1)`` faults, each on a command drawn at random, with fresh inputs in their
    own folder; ``one(rng, command, recipe, run, took)`` makes and checks one (``took``:
    the command's whole run on this machine, measured first, in s) and says whether the
    fault left a result ("ok") or stopped the command cleanly ("error")."""
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    by_name = recipes(root)
    took: dict[str, float] = {}
    for k in range(count(1)):
        command = rng.choice(sorted(by_name))
        recipe = by_name[command]
        if command not in took:
            recipe.make(root / f"calibrate-{command}")
            took[command], done = whole_run(recipe.argv(root / f"calibrate-{command}",
                                                        root / f"calibrate-{command}" / "out"))
            assert_result(done, recipe.codes)
        run = root / f"run{k}"
        found = len(tally.findings)
        run_one(tally, f"{name} #{k} ({command}; folder {run})",
                partial(one, rng, command, recipe, run, took[command]), limit=600)
        if len(tally.findings) == found:
            shutil.rmtree(run, ignore_errors=True)  # a finding keeps its folder
    return tally


SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)


def test_a_stopping_signal_at_a_random_moment(tmp_path: Path) -> None:
    def one(rng: random.Random, command: str, recipe: Recipe, run: Path, took: float) -> str:
        inputs = recipe.make(run)
        before = digest(inputs)
        signum = rng.choice(SIGNALS)
        after = rng.uniform(0.0, took)
        proc = subprocess.Popen([sys.executable, "-m", "withme", *recipe.argv(run, run / "out")],
                                env=child_env(), stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        try:
            try:
                _, err = proc.communicate(timeout=after)
                sent = False
            except subprocess.TimeoutExpired:
                proc.send_signal(signum)
                _, err = proc.communicate(timeout=30)
                sent = True
            deadline = time.monotonic() + 10
            while live_group(proc.pid) and time.monotonic() < deadline:
                time.sleep(0.2)
            assert not live_group(proc.pid), f"processes {live_group(proc.pid)} outlived the run"
        finally:
            for pid in live_group(proc.pid):
                os.kill(pid, signal.SIGKILL)
        what = f"{signal.Signals(signum).name} after {after:.2f} s of {took:.2f}"
        assert "Traceback" not in err, (what, err[-2000:])
        if proc.returncode not in recipe.codes:
            assert sent, (what, proc.returncode, err[-2000:])
            # the shell's status; a signal that came before Python's handlers were set
            # ends the process the way the system does (no output at all)
            assert proc.returncode in (128 + signum, 130, -signum), (what, proc.returncode)
            assert proc.returncode == -signum or err.strip(), (what, "no word of the stop")
        assert digest(inputs) == before, (what, "an input changed")
        check_folder(run)
        if proc.returncode in recipe.codes:
            return "ok"
        _, again = whole_run(recipe.argv(run, run / "out"))
        assert_result(again, recipe.codes)
        assert digest(inputs) == before, (what, "an input changed on the rerun")
        check_folder(run)
        return "error"  # stopped, then redone

    assert_no_findings(_faults("fault signal", tmp_path, one))


def _mount(folder: Path, size: int) -> bool:
    folder.mkdir(parents=True, exist_ok=True)
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(folder)],
                          capture_output=True)
    return done.returncode == 0


def _can_mount(tmp_path: Path) -> bool:
    if os.geteuid() != 0:
        return False
    ok = _mount(tmp_path / "probe", 4096)
    if ok:
        subprocess.run(["umount", str(tmp_path / "probe")], check=False)
    return ok


def _size(folder: Path) -> int:
    return sum(p.stat().st_size for p in folder.rglob("*") if p.is_file())


def test_a_disk_that_fills_up_at_a_random_point(tmp_path: Path) -> None:
    if not _can_mount(tmp_path):
        pytest.skip("needs to mount a small tmpfs (root); the fixed full-disk cases in "
                    "tests/io/test_outputs_safe.py run with a file-size limit instead")
    needs: dict[str, int] = {}

    def one(rng: random.Random, command: str, recipe: Recipe, run: Path, took: float) -> str:
        inputs = recipe.make(run)
        before = digest(inputs)
        if command not in needs:  # the size of the outputs of a whole run
            needs[command] = _size(tmp_path / f"calibrate-{command}" / "out")
        size = rng.randint(4096, max(8192, needs[command] + needs[command] // 4))
        disk = run / "disk"
        assert _mount(disk, size)
        try:
            _, done = whole_run(recipe.argv(run, disk / "out"))
            what = f"a {size} B disk, {needs[command]} B written by a whole run"
            assert "Traceback" not in done.stderr, (what, done.stderr[-2000:])
            if done.returncode not in recipe.codes:
                h.clean_error(done.returncode, done.stderr, match="(?i)no space|disk is full")
            elif done.returncode == 1:  # batch: a session that failed is named
                assert (disk / "out" / "failures.csv").exists(), (what, done.stderr[-2000:])
            assert not _temporaries(disk), (what, _temporaries(disk))
            assert digest(inputs) == before, (what, "an input changed")
            check_folder(disk)
            if done.returncode == 0:
                return "ok"
            subprocess.run(["mount", "-o", "remount,size=256m", str(disk)], check=True)
            _, again = whole_run(recipe.argv(run, disk / "out"))
            assert_result(again, (0,))
            assert digest(inputs) == before, (what, "an input changed on the rerun")
            check_folder(disk)
            return "error"  # stopped by the full disk, then redone
        finally:
            subprocess.run(["umount", str(disk)], check=False)

    assert_no_findings(_faults("fault full disk", tmp_path, one))


def test_two_runs_on_one_out(tmp_path: Path) -> None:
    def one(rng: random.Random, command: str, recipe: Recipe, run: Path, took: float) -> str:
        inputs = recipe.make(run)
        before = digest(inputs)
        gap = rng.uniform(0.0, took)
        argv = [sys.executable, "-m", "withme", *recipe.argv(run, run / "out")]
        first = subprocess.Popen(argv, env=child_env(), stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
        time.sleep(gap)
        second = subprocess.Popen(argv, env=child_env(), stdout=subprocess.DEVNULL,
                                  stderr=subprocess.PIPE, text=True)
        ends = []
        for proc in (first, second):
            try:
                _, err = proc.communicate(timeout=600)
            finally:
                if proc.poll() is None:
                    proc.kill()
            ends.append((proc.returncode, err))
        what = f"the second {gap:.2f} s after the first, whose whole run takes {took:.2f} s"
        for code, err in ends:
            assert "Traceback" not in err, (what, err[-2000:])
            if code not in recipe.codes:
                h.clean_error(code, err)
        assert any(code in recipe.codes for code, _ in ends), (what, ends)
        assert digest(inputs) == before, (what, "an input changed")
        check_folder(run)
        return "ok" if all(code in recipe.codes for code, _ in ends) else "error"

    assert_no_findings(_faults("fault two runs", tmp_path, one))
