"""Camera intrinsics: defaults, OpenCV calibration files, ROS camera_info."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.errors import WithmeError
from withme.geometry.camera import CameraIntrinsics, read_camera_info

cv2 = pytest.importorskip("cv2")

ROS_YAML = """image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [500.1, 0.0, 320.5, 0.0, 501.2, 240.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.1, -0.2, 0.001, 0.002, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
"""


def test_default_from_image_size() -> None:
    cam = CameraIntrinsics.from_image_size(640, 360)
    assert cam.fx == pytest.approx(320 / np.tan(np.radians(30)))
    assert (cam.cx, cam.cy, cam.width, cam.height) == (320, 180, 640, 360)
    assert not cam.dist.any()
    with pytest.raises(WithmeError, match="positive image size"):
        CameraIntrinsics.from_image_size(0, 10)
    with pytest.raises(WithmeError, match="'hfov_deg' between 0 and 180"):
        CameraIntrinsics.from_image_size(10, 10, hfov_deg=200)


def test_invalid_intrinsics() -> None:
    with pytest.raises(WithmeError, match="positive focal length 'fx'"):
        CameraIntrinsics(0, 1, 0, 0)
    with pytest.raises(WithmeError, match="finite principal point 'cy'"):
        CameraIntrinsics(1, 1, 0, float("nan"))
    with pytest.raises(WithmeError, match="distortion coefficients, but got 3"):
        CameraIntrinsics(1, 1, 0, 0, np.zeros(3))


def test_scaled_to() -> None:
    cam = CameraIntrinsics(600, 600, 320, 240, np.zeros(5), 640, 480)
    half = cam.scaled_to(320, 240)
    assert (half.fx, half.cx, half.cy) == (300, 160, 120)
    assert cam.scaled_to(640, 480) is cam


def test_ros_camera_info(tmp_path: Path) -> None:
    path = tmp_path / "cam.yaml"
    path.write_text(ROS_YAML)
    cam = read_camera_info(path)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (500.1, 501.2, 320.5, 240.5)
    np.testing.assert_allclose(cam.dist, [0.1, -0.2, 0.001, 0.002, 0.0])
    assert (cam.width, cam.height) == (640, 480)


@pytest.mark.parametrize("suffix", [".yml", ".xml"])
def test_opencv_calibration_round_trip(tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"calib{suffix}"
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 1280)
    fs.write("image_height", 720)
    fs.write("camera_matrix", np.array([[900.0, 0, 640], [0, 905.0, 360], [0, 0, 1]]))
    fs.write("distortion_coefficients", np.array([[0.1, -0.05, 0.0, 0.001, 0.02]]))
    fs.release()
    cam = read_camera_info(path)
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (900, 905, 640, 360)
    np.testing.assert_allclose(cam.dist, [0.1, -0.05, 0.0, 0.001, 0.02])
    assert (cam.width, cam.height) == (1280, 720)


def test_camera_file_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"nope\.yaml: camera file not found"):
        read_camera_info(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("camera_matrix: [1, 2, 3\n  ]]]: {")
    with pytest.raises(WithmeError, match=r"bad\.yaml"):
        read_camera_info(bad)
    other = tmp_path / "other.yaml"
    other.write_text("fps: 30\n")
    with pytest.raises(WithmeError, match=r"other\.yaml: expected an OpenCV calibration or a ROS"):
        read_camera_info(other)
    short = tmp_path / "short.yaml"
    short.write_text("camera_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 0, 0]\n")
    with pytest.raises(WithmeError, match=r"short\.yaml: expected 'camera_matrix' with 9 numbers"):
        read_camera_info(short)
    zero = tmp_path / "zero.yaml"
    zero.write_text("camera_matrix:\n  data: [0, 0, 1, 0, 1, 1, 0, 0, 1]\n")
    with pytest.raises(WithmeError, match=r"zero\.yaml: Expected a positive focal length"):
        read_camera_info(zero)
    nocam = tmp_path / "nocam.yml"
    fs = cv2.FileStorage(str(nocam), cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 10)
    fs.release()
    with pytest.raises(WithmeError, match=r"nocam\.yml: expected a 3x3 'camera_matrix'"):
        read_camera_info(nocam)


def test_camera_file_that_is_empty_a_list_or_has_a_bad_width(tmp_path: Path) -> None:
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    with pytest.raises(WithmeError, match=r"empty.yaml: (expected a mapping|.*empty)"):
        read_camera_info(empty)
    with pytest.raises(WithmeError, match=r"list.yaml: expected a mapping of keys"):
        read_camera_info(listed)
    bad = tmp_path / "bad.yaml"
    bad.write_text("image_width: abc\ncamera_matrix: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")
    with pytest.raises(WithmeError, match=r"bad.yaml: 'image_width' must be a whole number"):
        read_camera_info(bad)


@pytest.mark.parametrize("extra", ["", "# opencv-matrix\n"])  # the ROS and OpenCV paths
def test_a_file_opencv_loops_on_is_an_error(tmp_path: Path, extra: str) -> None:
    """OpenCV's YAML reader loops forever on this file (found by the fuzz suite, seed
    15924884, minimised): the reading gives up after PARSE_TIMEOUT with an error naming the
    file, instead of hanging `withme track --camera-info` forever. In a child process: the
    looping thread keeps a core busy until its process ends."""
    pytest.importorskip("cv2")
    import subprocess
    import sys
    import time

    path = tmp_path / "loops.yml"
    path.write_text(extra + "   cols: 5\n-: -0\n   data: [ 0.1, -0.2, 0., 0., 0. ]\n")
    good = tmp_path / "good.yaml"
    good.write_text("camera_matrix:\n  rows: 3\n  cols: 3\n  data: [500, 0, 320, 0, 500, 240, "
                    "0, 0, 1]\n")
    code = (
        "import sys, withme.geometry.camera as c\n"
        "from withme.errors import WithmeError\n"
        "c.PARSE_TIMEOUT = 0.5\n"
        "try:\n"
        "    c.read_camera_info(sys.argv[1])\n"
        "except WithmeError as e:\n"
        "    print(e)\n"
        "print('good', c.read_camera_info(sys.argv[2]).fx)\n"  # still reads, same thread
    )
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-c", code, str(path), str(good)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert time.monotonic() - start < 30.0
    lines = proc.stdout.splitlines()
    assert lines[0].startswith(f"{path}: OpenCV's reader did not finish within 0.5 s"), lines
    assert lines[1] == "good 500.0"
