"""The temporary file of an atomic write whose process was killed before its rename is
removed by the next run that writes into its folder, with one warning naming it; never a
live process's, never a file whose name is not exactly withme's pattern.

Names are generated (random names of every kind, then near misses of each); the dead pid is
that of a real process that has ended, the live one that of a real process still running.
"""

from __future__ import annotations

import os
import random
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

from withme.errors import WithmeWarning
from withme.io.files import (
    _temporary_filename,
    atomic_open,
    remove_stale_temporaries,
    temporary_owner,
    write_text_atomic,
)
from withme.io.lock import pid_alive

ALPHABET = "abcXYZ019 _-.,()[]éß漢😀"


def _names(seed: int, n: int) -> Iterator[str]:
    rng = random.Random(seed)
    yield from ("focus.csv", "session.json", "annotated.mp4", "x", ".hidden", "a.b.c",
                "a.123.tmp", ".a.5.tmp.csv", "report.tar.gz", "ends.with.dot.", "x" * 250,
                "y" * 240 + ".csv")
    for _ in range(n):
        name = "".join(rng.choice(ALPHABET) for _ in range(rng.randint(1, 60)))
        if name not in (".", ".."):
            yield name + rng.choice(["", ".csv", ".json", ".mp4", "." + "s" * 40])


def test_every_temporary_name_is_recognised_with_its_pid() -> None:
    for name in _names(7, 500):
        for pid in (1, 42, 4_194_304):
            assert temporary_owner(_temporary_filename(name, pid)) == pid, (name, pid)


def test_near_misses_of_the_pattern_are_not_withme_temporaries() -> None:
    plain = [n for n in _names(8, 300) if not n.startswith(".") and ".tmp" not in n
             and n != "withme" and len(n.encode()) < 200]
    assert len(plain) > 250
    for name in plain:
        tmp = _temporary_filename(name, 123)
        misses = [tmp[1:],                                    # not hidden
                  tmp.replace(".123.tmp", ".0123.tmp"),        # numbers that are no pid
                  tmp.replace(".123.tmp", ".12a3.tmp"),
                  tmp.replace(".123.tmp", ".-123.tmp"),
                  tmp.replace(".123.tmp", ".tmp"),
                  tmp + "x", tmp + ".bak", tmp + "~"]          # another suffix
        for miss in misses:
            assert temporary_owner(miss) is None, (name, miss)
    for user in (".bashrc", "notes.12.tmp.csv", ".notes.12.tmp.txt", ".focus.csv.12.tmp",
                 ".focus.csv.12.tmp.json", ".withme.12.tmp.a.b", ".withme.12.tmp.",
                 ".focus.csv.-3.tmp.csv", ".focus.csv.0.tmp.csv", ".withme.lock"):
        assert temporary_owner(user) is None, user


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    assert not pid_alive(proc.pid)
    return proc.pid


@pytest.fixture
def live_pid() -> Iterator[int]:
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(120)"])
    try:
        yield proc.pid
    finally:
        proc.kill()
        proc.wait()


def _folder(root: Path, dead: int, live: int) -> tuple[dict[str, bytes], list[str], list[str]]:
    """A folder with a user's files (look-alikes of the pattern among them), temporary files
    of a dead process and of a live one; (the user's files, the dead's, the live's)."""
    root.mkdir(parents=True, exist_ok=True)
    user = {"focus.csv": b"t,person,targets\n", f".notes.{dead}.tmp.txt": b"mine\n",
            f"focus.csv.{dead}.tmp.csv": b"mine too\n", ".withme.lock.bak": b"x\n",
            f".focus.csv.{dead}.tmp.csv.bak": b"a backup\n"}
    for name, data in user.items():
        (root / name).write_bytes(data)
    stale = [_temporary_filename(n, dead) for n in ("focus.csv", "withmeness.csv",
                                                    "session.json", "z" * 250 + ".csv")]
    held = [_temporary_filename("focus.csv", live), _temporary_filename("summary.csv",
                                                                        os.getpid())]
    for name in stale + held:
        (root / name).write_bytes(b"half a tab")  # no line end: cut off mid-write
    return user, stale, held


def test_the_next_write_removes_the_dead_runs_temporaries_only(tmp_path: Path,
                                                               live_pid: int) -> None:
    dead = _dead_pid()
    user, stale, held = _folder(tmp_path / "s", dead, live_pid)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        write_text_atomic(tmp_path / "s" / "summary.txt", "done\n", "summary")
        write_text_atomic(tmp_path / "s" / "other.txt", "done\n", "summary")  # once a folder
    messages = [str(w.message) for w in caught if issubclass(w.category, WithmeWarning)]
    assert len(messages) == 1, messages
    assert f"removed {len(stale)} temporary file(s)" in messages[0]
    assert f"pid {dead}, no longer running" in messages[0]
    assert all(name in messages[0] for name in stale)
    left = {p.name for p in (tmp_path / "s").iterdir()}
    assert not left & set(stale)
    assert set(held) <= left  # a live process's, this one's included
    assert {n: (tmp_path / "s" / n).read_bytes() for n in user} == user
    assert (tmp_path / "s" / "summary.txt").read_text() == "done\n"
    assert remove_stale_temporaries(tmp_path / "s") == []  # looked at once per process


def test_a_write_without_sync_is_as_atomic_and_sweeps_the_same(
        tmp_path: Path, live_pid: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """``durable=False`` (a batch worker's progress file, rewritten 5 times a second) skips
    only the sync to disk: the same temporary name while it is written (so that a run
    killed mid-write leaves one the next write removes), the dead's temporaries removed
    with the same warning, the file replaced whole. The syncs are counted by a wrapper
    that still makes them."""
    synced: list[int] = []
    real_fsync = os.fsync

    def counted(fd: int) -> None:
        synced.append(fd)
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", counted)
    dead = _dead_pid()
    user, stale, held = _folder(tmp_path / "s", dead, live_pid)
    target = tmp_path / "s" / "a.json"
    target.write_text('{"frames": 0}', encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with atomic_open(target, "progress file", durable=False) as f:
            f.write('{"frames": 25}')
            writing = [n for n in os.listdir(tmp_path / "s") if n not in user
                       and n not in held and n != "a.json"]
            assert writing == [_temporary_filename("a.json", os.getpid())]
            assert temporary_owner(writing[0]) == os.getpid()
            assert target.read_text(encoding="utf-8") == '{"frames": 0}'  # not yet replaced
    messages = [str(w.message) for w in caught if issubclass(w.category, WithmeWarning)]
    assert len(messages) == 1 and f"removed {len(stale)} temporary file(s)" in messages[0]
    assert target.read_text(encoding="utf-8") == '{"frames": 25}'
    assert synced == []
    assert write_text_atomic(target, '{"frames": 50}', "progress file",
                             durable=False).read_text(encoding="utf-8") == '{"frames": 50}'
    assert synced == []
    write_text_atomic(tmp_path / "s" / "summary.txt", "done\n", "summary")  # durable
    assert len(synced) == 1
    left = {p.name for p in (tmp_path / "s").iterdir()}
    assert left == set(user) | set(held) | {"a.json", "summary.txt"}


def _attend(poses: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "withme", "attend", str(poses), "--scene", "hri2016",
            "--preset", "hri2016", "--out", str(out), "--quiet"]


def _pose_table(path: Path, rows: int) -> Path:
    path.write_text("source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person\n" + "".join(
        f"v.mp4,{i},{i / 10:.4f},0,{(i % 60) - 30},-5.0,2.0,0.01,0.02,0.6,0.9,0\n"
        for i in range(rows)), encoding="utf-8")
    return path


def test_attend_removes_a_killed_runs_temporary_and_says_so(tmp_path: Path,
                                                            live_pid: int) -> None:
    dead = _dead_pid()
    out = tmp_path / "out"
    user, stale, held = _folder(out, dead, live_pid)
    poses = _pose_table(tmp_path / "poses.csv", 50)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    done = subprocess.run(_attend(poses, out), capture_output=True, text=True, env=env,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "temporary file(s)" in line]
    assert len(lines) == 1 and lines[0].startswith("warning: "), done.stderr
    assert all(name in lines[0] for name in stale) and f"pid {dead}," in lines[0]
    left = {p.name for p in out.iterdir()}
    assert not left & set(stale) and set(held) <= left
    assert {n: (out / n).read_bytes() for n in user if n != "focus.csv"} == \
        {n: d for n, d in user.items() if n != "focus.csv"}
    assert (out / "focus.csv").read_bytes().startswith(b"t,person,role,targets")  # the new one


def test_a_run_killed_mid_write_leaves_a_temporary_that_the_next_run_removes(
        tmp_path: Path) -> None:
    import time

    out = tmp_path / "out"
    out.mkdir()
    user = {"notes.txt": b"my notes\n", ".notes.1.tmp.txt": b"mine\n"}
    for name, data in user.items():
        (out / name).write_bytes(data)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    big = _pose_table(tmp_path / "big.csv", 20000)  # tables of seconds to write
    proc = subprocess.Popen(_attend(big, out), env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    caught: list[str] = []
    deadline = time.monotonic() + 300
    while not caught and proc.poll() is None and time.monotonic() < deadline:
        caught = [e.name for e in os.scandir(out) if temporary_owner(e.name) == proc.pid]
        if not caught:
            time.sleep(0.002)
    proc.kill()  # SIGKILL, mid-write: the rename never comes
    proc.wait(60)
    assert caught, "the run ended before any of its atomic writes was seen"
    left = [n for n in os.listdir(out) if temporary_owner(n) == proc.pid]
    assert left, "the kill came after the rename"
    small = _pose_table(tmp_path / "small.csv", 50)
    again = subprocess.run(_attend(small, out), capture_output=True, text=True, env=env,
                           timeout=300)
    assert again.returncode == 0, again.stderr
    line = [x for x in again.stderr.splitlines() if "temporary file(s)" in x]
    assert len(line) == 1 and all(n in line[0] for n in left), again.stderr
    assert not [n for n in os.listdir(out) if temporary_owner(n) is not None]
    assert {n: (out / n).read_bytes() for n in user} == user
