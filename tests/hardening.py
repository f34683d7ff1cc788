"""Small inputs for the hardening tests and the fuzz suite, generated here (no ../shared):
a session folder (robot log + ELAN), a hand-written ELAN document with a reference tier,
configurations, scenes, camera files, images and videos, and the check that a command
ended the way the documentation promises (exit 2 and one ``error:`` line, or success)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

#: A minimal ELAN 3.0 document: a focus tier with one annotation [0, 5) s, and a phase tier
#: of reference annotations (symbolic association) pointing at it.
EAF = """<?xml version="1.0" encoding="UTF-8"?>
<ANNOTATION_DOCUMENT xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" \
xsi:noNamespaceSchemaLocation="http://www.mpi.nl/tools/elan/EAFv3.0.xsd" AUTHOR="" \
DATE="2020-01-01T00:00:00+00:00" FORMAT="3.0" VERSION="3.0">
<HEADER MEDIA_FILE="" TIME_UNITS="milliseconds"/>
<TIME_ORDER>
<TIME_SLOT TIME_SLOT_ID="ts1" TIME_VALUE="0"/>
<TIME_SLOT TIME_SLOT_ID="ts2" TIME_VALUE="5000"/>
</TIME_ORDER>
<TIER LINGUISTIC_TYPE_REF="default-lt" TIER_ID="Attention focus">
<ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a1" TIME_SLOT_REF1="ts1" TIME_SLOT_REF2="ts2">\
<ANNOTATION_VALUE>robot</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>
</TIER>
<TIER LINGUISTIC_TYPE_REF="ref-lt" PARENT_REF="Attention focus" TIER_ID="Robot state">
<ANNOTATION><REF_ANNOTATION ANNOTATION_ID="a2" ANNOTATION_REF="a1">\
<ANNOTATION_VALUE>Presentation</ANNOTATION_VALUE></REF_ANNOTATION></ANNOTATION>
</TIER>
<LINGUISTIC_TYPE LINGUISTIC_TYPE_ID="default-lt" TIME_ALIGNABLE="true"/>
<LINGUISTIC_TYPE CONSTRAINTS="Symbolic_Association" LINGUISTIC_TYPE_ID="ref-lt" \
TIME_ALIGNABLE="false"/>
</ANNOTATION_DOCUMENT>
"""

#: A robot log of the same 5 s (50 ticks of 0.1 s, ``hri2016`` labels).
ROBOT_LOG = "".join(f"{i}:{'robot' if i % 10 < 7 else 'tablet'}\n" for i in range(50))

#: A study configuration in the shape of docs/study.md's.
CONFIG = """\
name = "fuzz-study"
tick = 0.1
[gaze_shift]
threshold = 0.5
rule = "other"
[sliding]
window = 2.0
step = 1.0
[tiers]
focus = "Attention focus"
phases = "Robot state"
[files]
robot_log = "capturedFoA.csv"
robot_log_stamp = "start"
elan = "*.eaf"
[labels]
other = ["other"]
unknown = ["lost_track"]
[targets]
Robot = ["robot", "nao"]
Tablet = ["tablet"]
[phases]
Presentation = ["Robot"]
Break = []
"""

#: A scene with a camera, a helper frame and two targets (one with a trajectory file).
SCENE = """\
name = "fuzz-scene"
[camera]
position = [0.3, 0.0, 0.05]
look_at = [-0.1, 0.0, 0.35]
[frames.table]
position = [0.0, 0.0, 0.0]
[targets.Robot]
parent = "table"
position = [0.4, 0.0, 0.4]
radius = 0.12
label = "robot"
[targets.Tablet]
parent = "table"
box = [0.2, 0.3, 0.02]
trajectory = "tablet.csv"
"""

TRAJECTORY = "t,x,y,z\n0,0.2,0.3,0.0\n1,0.25,0.3,0.0\n2,0.3,0.3,0.0\n"

PHASES_CSV = "start,end,phase\n0,2.5,Presentation\n2.5,5,Break\n"

FOCUS_CSV = "t,targets\n" + "".join(
    f"{i / 10:.4f},{'Robot' if i % 10 < 6 else ('?' if i % 10 == 9 else '')}\n" for i in range(50)
)

OPENCV_CAMERA = """\
%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 554.3, 0., 320., 0., 554.3, 240., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ 0.1, -0.2, 0., 0., 0. ]
"""

ROS_CAMERA = """\
image_width: 640
image_height: 480
camera_name: webcam
camera_matrix:
  rows: 3
  cols: 3
  data: [554.3, 0.0, 320.0, 0.0, 554.3, 240.0, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1, -0.2, 0.0, 0.0, 0.0]
"""

OPENCV_XML = """<?xml version="1.0"?>
<opencv_storage>
<image_width>640</image_width>
<image_height>480</image_height>
<camera_matrix type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt>
<data>554.3 0. 320. 0. 554.3 240. 0. 0. 1.</data></camera_matrix>
</opencv_storage>
"""


def write(path: Path, text: str | bytes) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def session(folder: Path, *, log: str = ROBOT_LOG, eaf: str = EAF) -> Path:
    """A session folder for ``--config`` :data:`CONFIG` (and the hri2016 preset)."""
    write(folder / "capturedFoA.csv", log)
    write(folder / "coding.eaf", eaf)
    return folder


def image(width: int = 96, height: int = 72, seed: int = 0) -> np.ndarray:
    """A BGR test card: gradients, a disc and some noise."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width]
    img = np.stack([x * 255 // max(width - 1, 1), y * 255 // max(height - 1, 1),
                    ((x - width / 2) ** 2 + (y - height / 2) ** 2 < (height / 3) ** 2) * 200],
                   axis=-1).astype(np.uint8)
    return np.clip(img + rng.integers(0, 20, img.shape), 0, 255).astype(np.uint8)


def png_bytes(width: int = 96, height: int = 72) -> bytes:
    import cv2

    ok, data = cv2.imencode(".png", image(width, height))
    assert ok
    return data.tobytes()


def write_video(path: Path, frames: int = 30, fps: float = 10.0, size: tuple[int, int] = (96, 72),
                faststart: bool = False) -> Path:
    """A video of ``frames`` test cards. ``faststart``: an MP4 with its index (``moov``) at
    the front, written with PyAV, as cameras and editors write them, so that a truncated
    copy still opens and announces its full frame count; else OpenCV's writer."""
    path.parent.mkdir(parents=True, exist_ok=True)
    w, h = size
    if faststart:
        import av

        with av.open(str(path), "w", format="mp4", options={"movflags": "faststart"}) as out:
            stream = out.add_stream("mpeg4", rate=int(fps))
            stream.width, stream.height, stream.pix_fmt = w, h, "yuv420p"
            for i in range(frames):
                frame = av.VideoFrame.from_ndarray(image(w, h, i), "bgr24")
                for packet in stream.encode(frame):
                    out.mux(packet)
            for packet in stream.encode(None):
                out.mux(packet)
        return path
    import cv2

    fourcc = cv2.VideoWriter.fourcc(*("MJPG" if path.suffix == ".avi" else "mp4v"))
    writer = cv2.VideoWriter(str(path), fourcc, fps, (w, h))
    for i in range(frames):
        writer.write(image(w, h, i))
    writer.release()
    return path


def count_frames(path: Path) -> int:
    """Frames OpenCV decodes from a video file."""
    import cv2

    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    cap.release()
    return n


def clean_error(code: int, err: str, match: str | None = None) -> str:
    """Assert the CLI's promise for bad input: exit status 2, exactly one line starting
    with ``error:``, no traceback; and that the message matches ``match``."""
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert code == 2 and len(lines) == 1, (code, err[-2000:])
    if match is not None:
        assert re.search(match, err), (match, err[-2000:])
    return err
