"""The kill-safe video writer (withme.io.video.VideoWriter): what it writes reads back frame
for frame, and a process killed with SIGKILL while writing leaves a playable file."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import hardening as h
from conftest import TESTS
from withme.errors import WithmeError
from withme.io.video import FRAGMENT_SECONDS, VideoWriter, open_source


@pytest.mark.parametrize("suffix", [".mp4", ".mov", ".mkv", ".avi"])
def test_round_trip(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"v{suffix}"
    with VideoWriter(path, 10.0) as writer:
        for i in range(25):
            writer.write(h.image(97, 71, i))  # odd sizes lose their last column / row
    source = open_source(path)
    frames = list(source)
    assert len(frames) == 25 and source.fps == pytest.approx(10.0)
    assert frames[0][2].shape == (70, 96, 3)
    # lossy, but close to what was written
    assert np.abs(frames[3][2].astype(int) - h.image(97, 71, 3)[:70, :96].astype(int)).mean() < 12


def test_writer_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"cannot write a video with the suffix '.gif'; use one"):
        VideoWriter(tmp_path / "a.gif", 10)
    for fps in (0, -1, float("nan"), 5000, True):
        with pytest.raises(WithmeError, match=r"frame rate above 0 and at most 1000"):
            VideoWriter(tmp_path / "a.mp4", fps)  # type: ignore[arg-type]
    (tmp_path / "dir.mp4").mkdir()
    with pytest.raises(WithmeError, match=r"dir.mp4: the annotated video must be a file"):
        VideoWriter(tmp_path / "dir.mp4", 10)
    writer = VideoWriter(tmp_path / "b.mp4", 10)
    writer.write(h.image(64, 48))
    with pytest.raises(WithmeError, match=r"a frame of 32x32 pixels after frames of 64x48"):
        writer.write(h.image(32, 32))
    writer.close()
    writer.close()  # twice is fine


WRITE_SLOWLY = """
import sys, time
sys.path.insert(0, sys.argv[3])
import hardening as h
from withme.io.video import VideoWriter
w = VideoWriter(sys.argv[1], float(sys.argv[2]))
for i in range(100000):
    w.write(h.image(96, 72, i))
    print(i, flush=True)
    time.sleep(1 / float(sys.argv[2]))
"""


@pytest.mark.parametrize("suffix", [".mp4", ".mkv"])
def test_sigkill_leaves_a_playable_file(tmp_path: Path, suffix: str) -> None:
    """Killed after about 2 s of writing at 20 fps: the file plays, and it lost at most the
    fragment in progress and the one whose closing keyframe was still in the encoder (the
    fragments are 0.5 s of video, not of the wall clock: on a loaded machine the encoder
    lags the frames handed to it, so a wall-clock bound would fail without a fault)."""
    path = tmp_path / f"killed{suffix}"
    fps = 20.0
    proc = subprocess.Popen([sys.executable, "-c", WRITE_SLOWLY, str(path), str(fps),
                             str(TESTS)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None
    written: list[tuple[float, int]] = []
    for line in proc.stdout:  # about 2 s of writing from the first frame (imports aside)
        written.append((time.monotonic(), int(line)))
        if written[-1][0] - written[0][0] > 2.0:
            break
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    played = h.count_frames(path)
    per_fragment = round(fps * FRAGMENT_SECONDS)
    assert len(written) >= 2 * per_fragment + 10  # about 2 s of frames were handed over
    assert played >= len(written) - 2 * per_fragment, (played, len(written))
    assert played >= 10
