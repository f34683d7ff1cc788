"""Camera files are checked as the product's own input (cases of the fuzz report): a
transposed (MATLAB-layout) K, skew, K[2,2] != 1, fx = 1e-300, a non-finite entry, an
equidistant distortion model, a calibration of another size or aspect ratio."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.cli import main
from withme.errors import WithmeError, WithmeWarning
from withme.geometry.camera import CameraIntrinsics, read_camera_info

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


def test_another_size_scales_only_with_the_same_aspect_ratio() -> None:
    cam = CameraIntrinsics(900, 900, 640, 360, np.zeros(5), 1280, 720)
    with pytest.warns(WithmeWarning, match="1280x720 is scaled to the 640x360"):
        half = cam.scaled_to(640, 360)
    assert (half.fx, half.cx, half.cy) == (450, 320, 180)
    with pytest.raises(WithmeError, match="1280x720 images, but the images are 450x450"):
        cam.scaled_to(450, 450)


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
