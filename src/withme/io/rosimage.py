"""ROS camera messages as withme's inputs: images to BGR arrays, ``camera_info`` to intrinsics.

The functions take the fields of the messages (not the message classes), so that the same
code serves the live node (rospy's genpy messages) and bags (rosbags' dataclasses).

``sensor_msgs/Image`` encodings (the names of ``sensor_msgs/image_encodings.h``):

========================  ==============================================================
``bgr8``, ``8UC3``        3 bytes a pixel, blue first (OpenCV's order)
``rgb8``                  3 bytes a pixel, red first
``bgra8``, ``rgba8``      4 bytes a pixel; alpha dropped
``mono8``, ``8UC1``       1 byte a pixel, grey
``yuv422``                UYVY, 2 bytes a pixel (``image_encodings.h``: "the UYVY version
                          of YUV422"; what ROS 1 cameras publish under that name)
``yuv422_yuy2``           YUYV (the ROS 2 name for the other byte order)
========================  ==============================================================

Rows may be padded (``step`` bytes a row, at least ``width`` pixels); the data is exactly
``height * step`` bytes, as ``sensor_msgs/Image`` defines it (more bytes would mean a wrong
``step``, and a sheared image). ``is_bigendian`` does not matter for these 8-bit encodings.
``sensor_msgs/CompressedImage`` (``format`` e.g. ``jpeg``, ``png`` or ``bgr8; jpeg
compressed bgr8``) is decoded by OpenCV. No image is larger than :data:`MAX_IMAGE_BYTES`
(its declared ``height * step``, its data, or a compressed image's decoded pixels).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.errors import InputFileError
from withme.geometry.camera import CameraIntrinsics

Image = NDArray[np.uint8]

#: Encoding -> bytes a pixel, for the encodings :func:`image_to_bgr` reads.
ENCODINGS: dict[str, int] = {
    "bgr8": 3,
    "8UC3": 3,
    "rgb8": 3,
    "bgra8": 4,
    "rgba8": 4,
    "mono8": 1,
    "8UC1": 1,
    "yuv422": 2,
    "yuv422_yuy2": 2,
}


#: Largest image read (bytes): what the largest cameras produce, an 8K frame (7680 x 4320
#: pixels) of 16-bit RGB, 7680 * 4320 * 6 = 199,065,600 bytes (about 200 MB; withme's
#: encodings are 8-bit, so this leaves room for row padding). A larger declared size is a
#: corrupt message (a wrong ``height`` or ``step``), refused before anything is allocated.
MAX_IMAGE_BYTES = 7680 * 4320 * 6


#: Bytes of a serialized image message beside its data (header, frame id, encoding or format
#: strings, sizes): a generous bound, for the check of a whole message before it is decoded.
MESSAGE_ROOM = 1 << 20


def check_image_bytes(nbytes: int, what: str, room: int = 0) -> None:
    """A WithmeError when ``nbytes`` (``what``: which size it is) is beyond
    :data:`MAX_IMAGE_BYTES` (and ``room`` bytes more, for a whole message)."""
    if nbytes > MAX_IMAGE_BYTES + room:
        raise InputFileError(
            f"{what} of {nbytes:,} bytes is larger than the largest image withme reads "
            f"({MAX_IMAGE_BYTES:,} bytes: an 8K frame of 16-bit RGB)"
        )


def image_to_bgr(
    encoding: str, width: int, height: int, step: int, data: bytes | bytearray | memoryview | Image
) -> Image:
    """The pixels of a ``sensor_msgs/Image`` as an ``(height, width, 3)`` BGR uint8 array.

    An encoding not in :data:`ENCODINGS`, a ``step`` shorter than a row, ``height * step``
    beyond :data:`MAX_IMAGE_BYTES`, or ``data`` that is not ``height * step`` bytes, is a
    :class:`~withme.errors.WithmeError` (the sizes are checked before any pixel is copied).
    """
    import cv2

    bpp = ENCODINGS.get(encoding)
    if bpp is None:
        raise InputFileError(
            f"unsupported image encoding {encoding!r}; expected one of {', '.join(ENCODINGS)}"
        )
    w, h, step = int(width), int(height), int(step)
    if w <= 0 or h <= 0:
        raise InputFileError(f"empty {encoding} image: {w}x{h} pixels")
    if step < w * bpp:
        raise InputFileError(
            f"invalid {encoding} image: {w}x{h} pixels with {step} bytes a row "
            f"(at least {w * bpp} needed)"
        )
    check_image_bytes(h * step, f"a {encoding} image of {w}x{h} pixels and {step} bytes a row")
    buf = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data
    buf = buf.reshape(-1)
    if buf.size < h * step:
        raise InputFileError(
            f"truncated {encoding} image: {buf.size} bytes for {h} rows of {step} bytes"
        )
    if buf.size > h * step:
        raise InputFileError(
            f"invalid {encoding} image: {buf.size:,} bytes of data for {h} rows of {step} bytes "
            f"({h * step:,}): its step or height is wrong"
        )
    rows = buf[: h * step].reshape(h, step)[:, : w * bpp]
    if bpp == 1:
        return np.asarray(cv2.cvtColor(rows, cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    pixels = rows.reshape(h, w, bpp)
    if encoding in ("bgr8", "8UC3"):
        return np.ascontiguousarray(pixels)
    if encoding == "rgb8":
        return np.ascontiguousarray(pixels[:, :, ::-1])
    if encoding == "bgra8":
        return np.ascontiguousarray(pixels[:, :, :3])
    if encoding == "rgba8":
        return np.ascontiguousarray(pixels[:, :, 2::-1])
    code = cv2.COLOR_YUV2BGR_UYVY if encoding == "yuv422" else cv2.COLOR_YUV2BGR_YUY2
    return np.asarray(cv2.cvtColor(np.ascontiguousarray(pixels), code), dtype=np.uint8)


def bgr_to_image(bgr: Image, encoding: str = "bgr8") -> tuple[int, int, int, bytes]:
    """``(width, height, step, data)`` of a BGR array in ``encoding`` (the inverse of
    :func:`image_to_bgr`, for publishers, bags and tests; YUV by OpenCV's conversion)."""
    import cv2

    if encoding not in ENCODINGS:
        raise InputFileError(
            f"unsupported image encoding {encoding!r}; expected one of {', '.join(ENCODINGS)}"
        )
    img = np.ascontiguousarray(bgr, dtype=np.uint8)
    h, w = img.shape[:2]
    out: Any
    if encoding in ("bgr8", "8UC3"):
        out = img
    elif encoding == "rgb8":
        out = img[:, :, ::-1]
    elif encoding == "bgra8":
        out = cv2.cvtColor(img, cv2.COLOR_BGR2BGRA)
    elif encoding == "rgba8":
        out = cv2.cvtColor(img, cv2.COLOR_BGR2RGBA)
    elif encoding in ("mono8", "8UC1"):
        out = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    else:
        out = _bgr_to_yuv422(img, uyvy=encoding == "yuv422")
    data = np.ascontiguousarray(out).tobytes()
    return w, h, w * ENCODINGS[encoding], data


def _bgr_to_yuv422(bgr: Image, uyvy: bool) -> Image:
    """BGR to packed YUV 4:2:2, BT.601 video range (Y in 16..235), the inverse of OpenCV's
    ``COLOR_YUV2BGR_UYVY``/``_YUY2``; chroma averaged over each pair of pixels; even width."""
    h, w = bgr.shape[:2]
    if w % 2:
        raise InputFileError(f"YUV 4:2:2 needs an even image width, but got {w}")
    b, g, r = (bgr[:, :, k].astype(np.float64) for k in range(3))
    y = 16 + 0.257 * r + 0.504 * g + 0.098 * b
    u = 128 - 0.148 * r - 0.291 * g + 0.439 * b
    v = 128 + 0.439 * r - 0.368 * g - 0.071 * b
    u = (u[:, 0::2] + u[:, 1::2]) / 2
    v = (v[:, 0::2] + v[:, 1::2]) / 2
    out = np.empty((h, w // 2, 4), dtype=np.float64)
    if uyvy:
        out[:, :, 0], out[:, :, 1], out[:, :, 2], out[:, :, 3] = u, y[:, 0::2], v, y[:, 1::2]
    else:
        out[:, :, 0], out[:, :, 1], out[:, :, 2], out[:, :, 3] = y[:, 0::2], u, y[:, 1::2], v
    return np.clip(np.rint(out), 0, 255).astype(np.uint8).reshape(h, w, 2)


def compressed_to_bgr(format_: str, data: bytes | bytearray | memoryview | Image) -> Image:
    """The pixels of a ``sensor_msgs/CompressedImage`` (JPEG, PNG, ...) as a BGR array; its
    data, and its decoded pixels, at most :data:`MAX_IMAGE_BYTES` (OpenCV's decoder bounds
    what it allocates to 2**30 pixels)."""
    import cv2

    buf = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data
    what = f"compressed image ({format_ or 'no format'})"
    check_image_bytes(buf.size, f"a {what}")
    size = _declared_size(buf, what)
    if size is not None:  # refused before it is decoded
        check_image_bytes(size[0] * size[1] * 3, f"a {what} of {size[0]}x{size[1]} pixels, "
                          "decoded to BGR,")
    img = cv2.imdecode(buf.reshape(-1), cv2.IMREAD_COLOR) if buf.size else None
    if img is None:
        raise InputFileError(f"{what} could not be decoded")
    check_image_bytes(img.size, f"a {what} of {img.shape[1]}x{img.shape[0]} pixels, decoded "
                      "to BGR,")
    return np.asarray(img, dtype=np.uint8)


def _declared_size(buf: Image, what: str) -> tuple[int, int] | None:
    """``(width, height)`` a compressed image's header declares (read by Pillow from its
    first MB, which decodes nothing yet), or None when Pillow cannot tell (OpenCV decides)."""
    import io
    import warnings

    from PIL import Image as PILImage

    try:
        with warnings.catch_warnings():  # its own warning for large images: ours is the error
            warnings.simplefilter("ignore", PILImage.DecompressionBombWarning)
            with PILImage.open(io.BytesIO(buf[: 1 << 20].tobytes())) as im:
                return int(im.size[0]), int(im.size[1])
    except PILImage.DecompressionBombError as exc:  # twice Pillow's limit: beyond ours too
        raise InputFileError(f"a {what}: {exc}") from None
    except Exception:  # not a format Pillow reads, or a damaged header
        return None


def camera_from_info(
    k: Sequence[float], d: Sequence[float], width: int, height: int
) -> CameraIntrinsics:
    """Intrinsics from the ``K`` (row-major 3x3) and ``D`` fields of a
    ``sensor_msgs/CameraInfo`` (``plumb_bob``/``rational_polynomial``: OpenCV's order). An
    all-zero ``K`` (an uncalibrated camera) is a :class:`~withme.errors.WithmeError`."""
    kk = np.asarray(k, dtype=np.float64).reshape(-1)
    if kk.size != 9 or not np.any(kk):
        raise InputFileError("camera_info has no calibration (K is all zeros)")
    dist = np.asarray(d, dtype=np.float64).reshape(-1)
    if dist.size == 0:
        dist = np.zeros(5)
    return CameraIntrinsics(
        float(kk[0]), float(kk[4]), float(kk[2]), float(kk[5]), dist, int(width), int(height)
    )
