"""Progress bars only on a terminal (or with ``--progress``), and a message (a warning, an
error) never on the line of a bar: ``withme analyze`` run in a pseudo-terminal (Python's
``pty``), as a user sees it, and with stderr into a file, as a log gets it."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import struct
import subprocess
import sys
import termios
from pathlib import Path

import pytest

import hardening as h

ERASE = re.compile(r"\x1b\[K")


def _shown_lines(raw: str) -> list[str]:
    """The lines a terminal shows: each ``\\r`` returns to the line's start and what follows
    overwrites it (erase-line sequences dropped; tqdm pads with spaces)."""
    shown = []
    for line in raw.replace("\r\n", "\n").split("\n"):
        screen = ""
        for piece in ERASE.sub("", line).split("\r"):
            screen = piece + screen[len(piece):]
        shown.append(screen.rstrip())
    return shown


def _analyze_argv(tmp_path: Path) -> list[str]:
    """Three sessions whose robot logs hold an unknown label (a warning each), then a
    folder that does not exist (an error), so that the run ends with an error while the
    sessions' bar is drawn."""
    study = h.write(tmp_path / "study.toml", h.CONFIG)
    sessions = [h.session(tmp_path / f"s{k}", log=h.ROBOT_LOG.replace("\n3:robot", "\n3:sofa"))
                for k in range(3)]
    return [sys.executable, "-m", "withme", "analyze", *map(str, sessions),
            str(tmp_path / "nonexistent"), "--config", str(study), "--out", str(tmp_path / "out"),
            "--no-report"]


def _run_on_terminal(argv: list[str]) -> tuple[int, str]:
    """Run with stderr on a pseudo-terminal; its exit status and what the terminal got."""
    master, slave = pty.openpty()
    # a terminal of 24 rows and 100 columns (a new pty has 0 columns, where tqdm draws nothing)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=slave)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=120), b"".join(chunks).decode("utf-8", "replace")


@pytest.mark.skipif(sys.platform == "win32", reason="pty is POSIX-only")
def test_on_a_terminal_messages_have_lines_of_their_own(tmp_path: Path) -> None:
    status, raw = _run_on_terminal(_analyze_argv(tmp_path))
    assert status == 2
    assert "sessions:" in raw and "\r" in raw  # the bar was drawn, and redrawn
    shown = _shown_lines(raw)
    messages = [line for line in shown if "warning:" in line or "error:" in line]
    assert sum("warning:" in line for line in messages) == 3
    assert sum("error:" in line for line in messages) == 1
    for line in messages:
        assert line.startswith(("warning:", "error:")), repr(line)
        assert "sessions:" not in line and "|" not in line.split(":", 1)[0], repr(line)
    assert "nonexistent" in next(line for line in messages if line.startswith("error:"))


def test_off_a_terminal_no_bar_unless_asked(tmp_path: Path) -> None:
    argv = _analyze_argv(tmp_path)
    plain = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    assert plain.returncode == 2
    assert "\r" not in plain.stderr and "sessions:" not in plain.stderr  # a log, no bar
    assert plain.stderr.count("warning:") == 3
    assert all(line.startswith(("warning:", "error:")) for line in plain.stderr.splitlines())

    asked = subprocess.run([*argv, "--progress", "--out", str(tmp_path / "out2")],
                           capture_output=True, text=True, timeout=120)
    assert asked.returncode == 2
    assert "sessions:" in asked.stderr  # the bar, though stderr is not a terminal
    pieces = asked.stderr.replace("\r", "\n").split("\n")
    messages = [p.strip(" ") for p in pieces if "warning:" in p or "error:" in p]
    assert len(messages) == 4 and all(m.startswith(("warning:", "error:")) for m in messages)
