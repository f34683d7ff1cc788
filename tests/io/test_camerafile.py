"""Camera files: OpenCV calibrations and ROS camera_info, checked as the product's own input
(cases of the fuzz report: a transposed, MATLAB-layout K, skew, K[2,2] != 1, fx = 1e-300, a
non-finite entry, an equidistant distortion model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.cli import main
from withme.errors import WithmeError
from withme.io.camerafile import read_camera_info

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

K = [[900.0, 0.0, 640.0], [0.0, 900.0, 360.0], [0.0, 0.0, 1.0]]


def _ros(path: Path, k: list[list[float]] | list[float], extra: str = "") -> Path:
    flat = np.asarray(k, dtype=object).reshape(-1).tolist()
    data = ", ".join(str(v) for v in flat)
    path.write_text(f"image_width: 1280\nimage_height: 720\ncamera_matrix:\n  rows: 3\n"
                    f"  cols: 3\n  data: [{data}]\n{extra}", encoding="utf-8")
    return path


def test_a_good_file_is_read(tmp_path: Path) -> None:
    cam = read_camera_info(_ros(tmp_path / "c.yaml", K, "distortion_model: plumb_bob\n"
                                "distortion_coefficients:\n  data: [0.1, 0, 0, 0, 0]\n"))
    assert (cam.fx, cam.cx, cam.cy, cam.width) == (900.0, 640.0, 360.0, 1280)


def test_a_transposed_matrix_is_refused_with_the_hint(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"c\.yaml: the camera matrix must be upper-triangular"
                                          r".*transposed"):
        read_camera_info(_ros(tmp_path / "c.yaml", np.array(K).T.tolist()))


@pytest.mark.parametrize(("k", "what"), [
    ([[900, 2.5, 640], [0, 900, 360], [0, 0, 1]], "skew"),
    ([[1800, 0, 1280], [0, 1800, 720], [0, 0, 2]], r"K\[2\]\[2\] = 1"),
    ([[1e-300, 0, 640], [0, 900, 360], [0, 0, 1]], "focal length fx = 1e-300"),
    ([[900, 0, 640], [0, 900, 360], [0, ".nan", 1]], "not a finite number"),
])
def test_matrices_withme_cannot_use_are_refused(tmp_path: Path, k: list[list[float]],
                                                what: str) -> None:
    with pytest.raises(WithmeError, match=what):
        read_camera_info(_ros(tmp_path / "c.yaml", k))


@pytest.mark.parametrize("model", ["equidistant", "fisheye", "kannala_brandt"])
def test_distortion_models_not_applied_are_refused(tmp_path: Path, model: str) -> None:
    path = _ros(tmp_path / "c.yaml", K, f"distortion_model: {model}\n"
                "distortion_coefficients:\n  data: [0.1, 0.01, 0, 0]\n")
    with pytest.raises(WithmeError, match=f"distortion_model '{model}' is not one withme"):
        read_camera_info(path)


def test_pose_with_a_bad_camera_file_is_a_clean_error(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    import cv2

    img = tmp_path / "img.jpg"
    cv2.imwrite(str(img), np.full((450, 450, 3), 100, np.uint8))
    bad = _ros(tmp_path / "c.yaml", np.array(K).T.tolist())
    assert main(["pose", str(img), "--out", str(tmp_path / "p.csv"), "--camera-info",
                 str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "c.yaml" in err and "Traceback" not in err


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
        "import sys, withme.io.camerafile as c\n"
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
