"""Frame sources: images, folders, videos, and their errors."""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from conftest import shared_path as shared
from withme.errors import WithmeError

cv2 = pytest.importorskip("cv2")
from withme.io.video import open_source, read_image  # noqa: E402


def _write_video(path: Path, n: int = 12, size: tuple[int, int] = (64, 48)) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10.0, size)
    for i in range(n):
        writer.write(np.full((size[1], size[0], 3), i * 10, np.uint8))
    writer.release()


def test_image_and_folder(tmp_path: Path) -> None:
    for i in range(3):
        cv2.imwrite(str(tmp_path / f"f{i}.png"), np.full((20, 30, 3), i, np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    src = open_source(tmp_path)
    frames = list(src)
    assert src.kind == "folder" and not src.is_video and src.frame_count == 3
    assert [f[0] for f in frames] == [0, 1, 2]
    assert [f[2][0, 0, 0] for f in frames] == [0, 1, 2]
    single = list(open_source(tmp_path / "f1.png"))
    assert len(single) == 1 and single[0][:2] == (0, 0.0)
    assert single[0][2].shape == (20, 30, 3) and single[0][2].dtype == np.uint8


def test_video_frames_and_times(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    _write_video(path)
    src = open_source(path)
    assert src.is_video and src.fps == pytest.approx(10.0)
    frames = list(src)
    assert len(frames) == 12
    assert [f[1] for f in frames[:3]] == pytest.approx([0.0, 0.1, 0.2])


def test_one_decoder_thread_gives_the_same_frames(tmp_path: Path) -> None:
    """A batch worker decodes with one FFmpeg thread: the same frames, to the bit (an
    H.264-like inter-coded clip: MPEG-4 part 2 from PyAV, decimated to 4 frames/s)."""
    from withme.io.video import VideoWriter

    path = tmp_path / "clip.mp4"
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, (72, 96, 3), dtype=np.uint8)
    with VideoWriter(path, 12.0) as out:
        for i in range(30):
            out.write(np.roll(base, i, axis=1))
    src = open_source(path).at_rate(4.0)
    one = list(src.with_decoder_threads(1))
    default = list(src)
    assert len(one) == len(default) == 10
    for (i, t, a), (j, u, b) in zip(one, default, strict=True):
        assert (i, t) == (j, u) and np.array_equal(a, b)
    with pytest.raises(WithmeError, match="at least 1 decoder thread"):
        src.with_decoder_threads(0)


def test_shared_video_metadata() -> None:
    src = open_source(shared("videos", "pyfeat_single_face.mp4"))
    assert src.frame_count == 72 and src.fps == pytest.approx(30, abs=0.5)


def test_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"missing\.mp4: file not found"):
        open_source(tmp_path / "missing.mp4")
    with pytest.raises(WithmeError, match=r"gone\.png: image file not found"):
        read_image(tmp_path / "gone.png")
    bad = tmp_path / "bad.jpg"
    bad.write_bytes(b"\xff\xd8 this is not a jpeg")
    with pytest.raises(WithmeError, match=r"bad\.jpg: not a readable image"):
        list(open_source(bad))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(WithmeError, match="empty: folder holds no images"):
        open_source(empty)
    junk = tmp_path / "junk.mp4"
    junk.write_bytes(b"\x00\x01 not a video" * 100)
    with pytest.raises(WithmeError, match=r"junk\.mp4: (not a readable video|no frame)"):
        open_source(junk)


def _avi_that_opencv_asserts_on(path: Path) -> Path:
    """An MJPEG AVI whose stream header FFmpeg refuses (so OpenCV's own AVI reader opens
    it) and whose third frame chunk claims 2 GB: that reader raises a cv2.error
    (``chunk.m_size <= 67108864``) from ``retrieve``. The fuzz suite found it
    (WITHME_FUZZ_SEED=932242125, .avi input #9156); this is the same failure, built."""
    import struct

    _write_video(path)
    data = bytearray(path.read_bytes())
    k = data.index(b"strf")
    data[k : k + 4] = b"Rtrf"
    chunks = [i for i in range(len(data) - 4) if data[i : i + 4] == b"00dc"]
    data[chunks[3] + 4 : chunks[3] + 8] = struct.pack("<I", 0x7FFFFFF0)
    path.write_bytes(bytes(data))
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened() and cap.getBackendName() == "CV_MJPEG"  # the reader that asserts
    cap.release()
    return path


def test_a_frame_opencv_cannot_decode_is_an_error_naming_it(tmp_path: Path) -> None:
    """A cv2.error while decoding (it was a raw traceback from `withme track`) is one error
    naming the file and the frame; the frames before it were given."""
    bad = _avi_that_opencv_asserts_on(tmp_path / "bad.avi")
    got = []
    with pytest.raises(WithmeError, match=r"bad\.avi: frame 2 cannot be decoded .*OpenCV: "
                                          r"\(-215:Assertion failed\) chunk\.m_size"):
        for index, _t, _img in open_source(bad):
            got.append(index)
    assert got == [0, 1]


def test_a_frame_opencv_cannot_decode_in_the_command(tmp_path: Path) -> None:
    import subprocess
    import sys

    bad = _avi_that_opencv_asserts_on(tmp_path / "bad.avi")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "withme", "track", str(bad), "--scene", "hri2016",
         "--preset", "hri2016", "--method", "paper", "--out", str(out), "--quiet"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "bad.avi: frame 2 cannot be decoded" in errors[0], proc.stderr
    # the logs of the frames before it are complete files (no face on these test cards)
    assert (out / "focus.csv").read_text().splitlines() == ["t,person,role,targets"]


def test_truncated_video(tmp_path: Path) -> None:
    original = shared("videos", "pyfeat_single_face.mp4").read_bytes()
    cut = tmp_path / "cut.mp4"
    cut.write_bytes(original[: len(original) // 3])
    with pytest.raises(WithmeError, match=r"cut\.mp4"):
        list(open_source(cut))


def test_camera_that_cannot_open() -> None:
    src = open_source(97)
    assert src.kind == "camera" and src.is_video and src.frame_count is None
    with pytest.raises(WithmeError, match="camera 97: cannot open the camera"):
        list(src)


# -- variable frame rate: times from the frames' timestamps --------------------------------
#: ms: 20 and 60 ms gaps (the average rate is not any frame's), then a 300 ms gap wider than
#: any before (320 -> 620 ms)
VFR_MS = [0, 20, 80, 100, 160, 180, 240, 260, 320, 620, 640, 700]


def _write_pyav(path: Path, pts: list[int], time_base: Fraction, codec: str = "mpeg4",
                fmt: str | None = None, size: tuple[int, int] = (64, 48)) -> None:
    """A video written with PyAV (``codec``, container ``fmt`` or the suffix's) whose frame k
    has the presentation time ``pts[k] * time_base`` and is a flat grey of 20 k."""
    av = pytest.importorskip("av")
    with av.open(str(path), "w", format=fmt) as container:
        stream = container.add_stream(codec, rate=30)
        stream.width, stream.height = size
        stream.pix_fmt = "yuv420p"
        stream.codec_context.time_base = stream.time_base = time_base
        for k, stamp in enumerate(pts):
            frame = av.VideoFrame.from_ndarray(
                np.full((size[1], size[0], 3), 20 * k, np.uint8), format="bgr24")
            frame.pts, frame.time_base = stamp, time_base
            for packet in stream.encode(frame):
                container.mux(packet)
        for packet in stream.encode():
            container.mux(packet)


def _write_vfr(path: Path, times_ms: list[int]) -> None:
    """An MPEG-4 video whose frames have the presentation times ``times_ms``."""
    _write_pyav(path, times_ms, Fraction(1, 1000))


def test_a_variable_frame_rate_video_has_its_frames_timestamps(tmp_path: Path) -> None:
    path = tmp_path / "vfr.mp4"
    _write_vfr(path, VFR_MS)
    src = open_source(path)
    frames = list(src)
    assert [i for i, _, _ in frames] == list(range(len(VFR_MS)))
    assert [t for _, t, _ in frames] == pytest.approx([ms / 1000 for ms in VFR_MS], abs=1e-9)
    # index / fps, the times before, were up to 0.2 s off
    drift = max(abs(i / src.fps - ms / 1000) for i, ms in enumerate(VFR_MS))
    assert drift > 0.15
    assert [round(float(img[0, 0, 0]) / 20) for _, _, img in frames] == list(range(len(VFR_MS)))


def test_a_variable_frame_rate_video_at_a_rate_keeps_the_frame_of_each_tick(
        tmp_path: Path) -> None:
    """At 5 Hz: the latest frame at or before each tick 0.2 k s, except where a gap wider
    than any before holds a tick whose frame was not retrieved: then the frame after it
    (documented: one frame late). Here the 300 ms gap (320 -> 620 ms) holds the ticks 0.4
    and 0.6 s; the widest gap before it is 60 ms, so the 320 ms frame was not retrieved (no
    tick in 320-380 ms) and the 620 ms frame stands in for it."""
    path = tmp_path / "vfr.mp4"
    _write_vfr(path, VFR_MS)
    kept = [(i, round(t, 6)) for i, t, _ in open_source(path).at_rate(5)]
    # ticks 0, 0.2, 0.4, 0.6: frames 0 (0 ms), 5 (180 ms), [8 (320 ms) late ->] 9 (620 ms)
    assert kept == [(0, 0.0), (5, 0.18), (9, 0.62)]
    # at 10 Hz: ticks 0-0.3 s get their own frames (0, 100, 180, 260 ms), the ticks 0.4-0.6
    # s in the wide gap the 620 ms frame, the tick 0.7 s the last frame (700 ms)
    kept10 = [i for i, _, _ in open_source(path).at_rate(10)]
    assert kept10 == [0, 3, 5, 7, 9, 11]


def test_a_constant_rate_video_at_a_rate_keeps_what_it_kept(tmp_path: Path) -> None:
    """The same frames as the rule before timestamps (a tick in [t, t + 1 / fps)), with
    the times index / fps exactly, on a 10 fps video at 3 Hz."""
    path = tmp_path / "clip.avi"
    _write_video(path, n=25)
    kept = [(i, t) for i, t, _ in open_source(path).at_rate(3)]
    fps = 10.0
    expected = [(i, i / fps) for i in range(25)
                if math.ceil(i / fps * 3 - 1e-9) / 3 < i / fps + 1 / fps - 1e-9]
    assert kept == expected


def test_shared_variable_rate_clip_times_are_its_timestamps() -> None:
    """The shared .mov clips mix 30 and 24 fps; their times were index / 26.4 fps (up to
    0.36 s off). Now they are the timestamps PyAV reads from the same file."""
    av = pytest.importorskip("av")
    path = shared("videos", "pyfeat_face_noface.mov")
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        stamps = [float(f.pts * stream.time_base) for f in container.decode(stream)]
    src = open_source(path)
    times = [t for _, t, _ in src]
    assert times == pytest.approx([s - stamps[0] for s in stamps], abs=1e-6)
    assert max(abs(i / src.fps - t) for i, t in enumerate(times)) > 0.3


def test_a_raw_stream_without_timestamps_warns_and_counts_frames(tmp_path: Path) -> None:
    """A raw H.264 stream has no container timestamps (OpenCV gives 0 ms for every frame):
    one warning, and the times index / fps."""
    from withme.errors import WithmeWarning

    path = tmp_path / "raw.h264"
    _write_pyav(path, list(range(12)), Fraction(1, 10), codec="libx264", fmt="h264")
    src = open_source(path)
    with pytest.warns(WithmeWarning, match=r"raw\.h264: frame 1 has no timestamp") as caught:
        times = [t for _, t, _ in src]
    assert len(caught) == 1
    assert times == [i / src.fps for i in range(12)]


def test_a_frame_time_beyond_seven_days_is_an_error_naming_the_frame(tmp_path: Path) -> None:
    """A timestamp beyond 7 days (a corrupt container: the fuzz found one in a bit-flipped
    AVI) is refused naming the video and the frame; it raised ``UnboundLocalError``, a local
    import later in the same function having made the error class a local name."""
    path = tmp_path / "late.mkv"  # Matroska keeps the millisecond stamps as written
    _write_pyav(path, [0, 40, 80, 700_000_000], Fraction(1, 1000))  # the last at 8.1 days
    src = open_source(path)
    with pytest.raises(WithmeError, match=r"late\.mkv: frame 3 has the timestamp 700000 s, "
                                          r"beyond 7 days"):
        list(src)
