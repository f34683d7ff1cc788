"""Camera files: an OpenCV calibration (YAML or XML of ``cv::FileStorage``) or a ROS
``camera_info`` YAML, read into :class:`withme.geometry.camera.CameraIntrinsics`.

A camera file is checked as the product's own input: K upper-triangular with K[2,2] = 1
(a transposed, MATLAB-layout K is refused with that hint), no skew, every entry finite, focal
lengths from :data:`~withme.geometry.camera.MIN_FOCAL` to
:data:`~withme.geometry.camera.MAX_FOCAL` pixels, and a ``distortion_model`` that withme
applies (:data:`~withme.geometry.camera.DISTORTION_MODELS`: OpenCV's pinhole models; a
fisheye/equidistant model is refused, not applied as plumb_bob). Every error names the file.
"""

from __future__ import annotations

import math
import threading
from pathlib import Path
from typing import Any

import numpy as np

from withme.errors import ConfigurationError, WithmeError, last_line
from withme.geometry.camera import (
    DISTORTION_MODELS,
    MAX_FOCAL,
    MIN_FOCAL,
    CameraIntrinsics,
    FloatArray,
)


def _read_matrix(fs: object, name: str) -> FloatArray | None:
    """A matrix node (``!!opencv-matrix``: rows, cols, dt, data) or a plain list of numbers,
    checked here and built from its numbers: OpenCV's own matrix reader corrupts memory on
    some malformed maps (``rows`` without ``cols`` or ``data``, found by the fuzz suite)."""
    node = fs.getNode(name)  # type: ignore[attr-defined]
    if node.empty():
        return None
    if node.isSeq():
        return np.array(_numbers(node, name), dtype=np.float64)
    if not node.isMap():
        raise ConfigurationError(
            f"'{name}' must be a matrix (rows, cols, dt, data) or a list of numbers."
        )
    keys = sorted(node.keys())
    if keys != ["cols", "data", "dt", "rows"]:
        raise ConfigurationError(
            f"'{name}': an opencv-matrix holds rows, cols, dt and data, once "
            f"each, but it has {keys}."
        )
    rows, cols = (_node_value(node.getNode(k)) for k in ("rows", "cols"))
    dt = _node_value(node.getNode("dt"))
    data = node.getNode("data")
    shape_ok = all(isinstance(v, float) and v.is_integer() and 1 <= v <= 64 for v in (rows, cols))
    if not shape_ok or dt not in ("u", "c", "w", "s", "i", "f", "d") or not data.isSeq():
        raise ConfigurationError(
            f"'{name}': expected whole rows and cols from 1 to 64, a one-channel "
            f"dt and a list of data, got rows {rows!r}, cols {cols!r}, dt {dt!r}."
        )
    values = _numbers(data, name)
    r, c = int(float(rows)), int(float(cols))  # type: ignore[arg-type]
    if len(values) != r * c:
        raise ConfigurationError(f"'{name}' is {r}x{c} but its data holds {len(values)} numbers.")
    return np.array(values, dtype=np.float64).reshape(r, c)


def _numbers(seq: object, name: str) -> list[float]:
    """The elements of a sequence node, which must all be numbers."""
    values = [_node_value(seq.at(i)) for i in range(seq.size())]  # type: ignore[attr-defined]
    if any(isinstance(v, str) for v in values):
        raise ConfigurationError(f"'{name}' holds values that are not numbers: {values[:9]!r}.")
    return [float(v) for v in values]  # type: ignore[arg-type]


#: Largest camera file read (bytes): calibrations are a few kB.
MAX_CAMERA_FILE = 1 << 20

#: Largest image side (pixels) a calibration file may claim.
MAX_IMAGE_SIDE = 100_000


#: Seconds OpenCV's FileStorage may take to parse a camera file (a calibration takes
#: milliseconds; the reader loops forever on some malformed files, found by the fuzz suite)
PARSE_TIMEOUT = 5.0


def _file_storage(path: Path, text: str) -> Any:
    """``cv2.FileStorage`` of ``text`` (read from memory), parsed in a thread given
    :data:`PARSE_TIMEOUT` s: a file OpenCV's parser loops on is an error instead of a hang
    (the thread keeps a core busy until the process ends, as nothing can stop it; OpenCV
    releases the GIL, so the rest goes on). Its cv2.error and SystemError are raised here."""
    import cv2

    box: dict[str, Any] = {}

    def parse() -> None:
        try:
            box["fs"] = cv2.FileStorage(text, cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_MEMORY)
        except BaseException as exc:  # handed to the caller
            box["error"] = exc

    worker = threading.Thread(target=parse, name="withme-camera-file", daemon=True)
    worker.start()
    worker.join(PARSE_TIMEOUT)
    if worker.is_alive():
        raise ConfigurationError(
            f"{path}: OpenCV's reader did not finish within {PARSE_TIMEOUT:g} s "
            "(it loops on some malformed files): not a readable camera file."
        )
    if "error" in box:
        raise box["error"]
    return box["fs"]


def _read_opencv(path: Path, text: str) -> CameraIntrinsics:
    from withme.errors import ConfigurationError, require_module

    require_module("cv2", "pose")
    import cv2

    try:
        # from memory: the text without its byte-order mark, which FileStorage refuses
        fs = _file_storage(path, text)
    except (cv2.error, SystemError):
        raise ConfigurationError(f"{path}: not a readable OpenCV calibration file.") from None
    if not fs.isOpened():
        raise ConfigurationError(f"{path}: not a readable OpenCV calibration file.")
    try:
        return _read_opencv_nodes(path, fs)
    except WithmeError as exc:
        message = str(exc)
        raise ConfigurationError(
            message if message.startswith(str(path)) else f"{path}: {message}"
        ) from None
    except (cv2.error, SystemError) as exc:  # a matrix whose rows x cols is not its data, ...
        raise ConfigurationError(
            f"{path}: malformed OpenCV calibration file ({last_line(exc)[:200]})."
        ) from None
    finally:
        fs.release()


def _read_opencv_nodes(path: Path, fs: object) -> CameraIntrinsics:
    """Intrinsics from the nodes of an open FileStorage."""
    k = _read_matrix(fs, "camera_matrix")
    if k is None:
        k = _read_matrix(fs, "cameraMatrix")
    d = _read_matrix(fs, "distortion_coefficients")
    if d is None:
        d = _read_matrix(fs, "dist_coeffs")
    if d is None:
        d = _read_matrix(fs, "distCoeffs")
    w = fs.getNode("image_width")  # type: ignore[attr-defined]
    h = fs.getNode("image_height")  # type: ignore[attr-defined]
    width = _whole(path, _node_value(w), "image_width") if not w.empty() else 0
    height = _whole(path, _node_value(h), "image_height") if not h.empty() else 0
    if k is None or k.size != 9:
        raise ConfigurationError(f"{path}: expected a 3x3 'camera_matrix', but found none.")
    k = k.reshape(3, 3)
    dist = np.zeros(5) if d is None else d.reshape(-1)
    model = fs.getNode("distortion_model")  # type: ignore[attr-defined]
    return _checked(path, k, dist, width, height,
                    None if model.empty() else _node_value(model))


def _checked(
    path: Path, k: FloatArray, dist: FloatArray, width: int, height: int,
    model: object = None,
) -> CameraIntrinsics:
    if model is not None and (not isinstance(model, str) or model not in DISTORTION_MODELS):
        raise ConfigurationError(
            f"{path}: distortion_model {model!r} is not one withme applies (it applies "
            f"{', '.join(DISTORTION_MODELS)}); undistort the images first, or calibrate "
            "with the pinhole model."
        )
    k = np.asarray(k, dtype=np.float64)
    if not np.all(np.isfinite(k)):
        raise ConfigurationError(
            f"{path}: the camera matrix holds a value that is not a finite number."
        )
    if k[2, 0] != 0 or k[2, 1] != 0 or k[1, 0] != 0:
        hint = (" It looks transposed (MATLAB writes K' with the principal point in the last "
                "row): transpose it." if k[0, 2] == 0 and k[1, 2] == 0 else "")
        raise ConfigurationError(
            f"{path}: the camera matrix must be upper-triangular "
            f"[[fx, 0, cx], [0, fy, cy], [0, 0, 1]], got {k.tolist()}.{hint}"
        )
    if k[2, 2] != 1:
        raise ConfigurationError(
            f"{path}: the camera matrix must have K[2][2] = 1, got "
            f"{float(k[2, 2])!r} (divide K by it)."
        )
    if abs(k[0, 1]) > 1e-9 * abs(k[0, 0]):
        raise ConfigurationError(
            f"{path}: the camera matrix has a skew K[0][1] = {float(k[0, 1])!r}; "
            "withme's pinhole model has none (calibrate with zero skew)."
        )
    for name, value in (("fx", float(k[0, 0])), ("fy", float(k[1, 1]))):
        if 0 < value < MIN_FOCAL or value > MAX_FOCAL:  # <= 0: the constructor says so
            raise ConfigurationError(
                f"{path}: focal length {name} = {value!r} pixels is outside "
                f"{MIN_FOCAL:g} to {MAX_FOCAL:g}."
            )
    try:
        return CameraIntrinsics(
            float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), dist, width, height
        )
    except WithmeError as exc:
        raise ConfigurationError(f"{path}: {exc}") from None


def _read_ros(path: Path, data: dict[str, object]) -> CameraIntrinsics:
    def matrix(key: str, size: int | None) -> FloatArray:
        node = data.get(key)
        values = node.get("data") if isinstance(node, dict) else node
        if not isinstance(values, list) or (size is not None and len(values) != size):
            want = f"{size} numbers" if size else "a list of numbers"
            raise ConfigurationError(f"{path}: expected '{key}' with {want} (ROS camera_info).")
        try:
            if any(isinstance(v, (str, bool)) for v in values):
                raise ValueError
            return np.asarray([float(v) for v in values], dtype=np.float64)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"{path}: '{key}' holds values that are not numbers."
            ) from None

    k = matrix("camera_matrix" if "camera_matrix" in data else "K", 9).reshape(3, 3)
    dkey = "distortion_coefficients" if "distortion_coefficients" in data else "D"
    dist = matrix(dkey, None) if dkey in data else np.zeros(5)
    width, height = (
        _whole(path, data.get(key, data.get(alt, 0)), key)
        for key, alt in (("image_width", "width"), ("image_height", "height"))
    )
    return _checked(path, k, dist, width, height, data.get("distortion_model"))


def _node_value(node: object) -> object:
    """A scalar FileStorage node as a number or a string."""
    if node.isString():  # type: ignore[attr-defined]
        return node.string()  # type: ignore[attr-defined]
    return node.real()  # type: ignore[attr-defined]


def _whole(path: str | Path, value: object, key: str) -> int:
    """A whole number of pixels from a calibration file (0 when absent), at most
    :data:`MAX_IMAGE_SIDE`."""
    number = 0.0 if value is None else value
    if isinstance(number, bool) or not isinstance(number, (int, float)):
        number = math.nan
    if not math.isfinite(number) or number != int(number) or not 0 <= number <= MAX_IMAGE_SIDE:
        raise ConfigurationError(
            f"{path}: '{key}' must be a whole number of pixels from 0 to {MAX_IMAGE_SIDE}, "
            f"got {value!r}."
        )
    return int(number)


def read_camera_info(path: str | Path) -> CameraIntrinsics:
    """Read intrinsics from an OpenCV calibration file (YAML or XML written by
    ``cv::FileStorage``: ``camera_matrix``, ``distortion_coefficients``, ``image_width``,
    ``image_height``) or a ROS ``camera_info`` YAML (``camera_matrix``/``K``,
    ``distortion_coefficients``/``D``)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigurationError(f"{p}: camera file not found.")
    try:
        size = p.stat().st_size
        if size > MAX_CAMERA_FILE:
            raise ConfigurationError(
                f"{p}: {size:,} bytes is not a camera file (a calibration is a "
                f"few kB; at most {MAX_CAMERA_FILE:,} bytes are read)."
            )
        text = p.read_text(encoding="utf-8", errors="replace").lstrip("\ufeff")
    except OSError as exc:
        raise ConfigurationError(f"{p}: cannot read the camera file ({exc.strerror}).") from None
    if text.lstrip().startswith("%YAML") or p.suffix.lower() == ".xml" or "opencv-matrix" in text:
        return _read_opencv(p, text)
    data = _parse_yaml_with_opencv(p, text)
    if "camera_matrix" not in data and "K" not in data:
        raise ConfigurationError(
            f"{p}: expected an OpenCV calibration or a ROS camera_info with 'camera_matrix', "
            "but found neither."
        )
    return _read_ros(p, data)


def _parse_yaml_with_opencv(path: Path, text: str) -> dict[str, object]:
    """The YAML subset of ROS camera_info files, parsed by OpenCV's FileStorage."""
    from withme.errors import ConfigurationError, require_module

    require_module("cv2", "pose")
    import cv2

    try:
        fs = _file_storage(path, "%YAML:1.0\n" + text)
    except (cv2.error, SystemError):
        raise ConfigurationError(f"{path}: invalid YAML.") from None
    if not fs.isOpened():
        raise ConfigurationError(f"{path}: invalid YAML.")
    out: dict[str, object] = {}
    try:
        root = fs.root()
        if not root.isMap():
            raise ConfigurationError(f"{path}: expected a mapping of keys such as camera_matrix.")
        for key in root.keys():
            node = root.getNode(key)
            if node.isMap():
                data = node.getNode("data")
                if not data.empty() and data.isSeq():
                    out[key] = {"data": [_node_value(data.at(i)) for i in range(data.size())]}
            elif node.isSeq():  # strings stay strings: "not numbers", never a silent 0
                out[key] = [_node_value(node.at(i)) for i in range(node.size())]
            elif node.isInt() or node.isReal():
                out[key] = node.real()
            elif node.isString():
                out[key] = node.string()
    finally:
        fs.release()
    return out
