"""ROS image encodings and camera_info, with known answers (no ROS needed)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("cv2", reason="the 'pose' extra is not installed")

from withme.errors import WithmeError
from withme.io.rosimage import (
    ENCODINGS,
    MAX_IMAGE_BYTES,
    bgr_to_image,
    camera_from_info,
    compressed_to_bgr,
    image_to_bgr,
)


def test_byte_orders_of_the_colour_encodings() -> None:
    # one pixel: blue 10, green 20, red 30 (and alpha 40)
    assert image_to_bgr("bgr8", 1, 1, 3, bytes([10, 20, 30]))[0, 0].tolist() == [10, 20, 30]
    assert image_to_bgr("rgb8", 1, 1, 3, bytes([30, 20, 10]))[0, 0].tolist() == [10, 20, 30]
    assert image_to_bgr("bgra8", 1, 1, 4, bytes([10, 20, 30, 40]))[0, 0].tolist() == [10, 20, 30]
    assert image_to_bgr("rgba8", 1, 1, 4, bytes([30, 20, 10, 40]))[0, 0].tolist() == [10, 20, 30]
    assert image_to_bgr("mono8", 1, 1, 1, bytes([77]))[0, 0].tolist() == [77, 77, 77]


def test_yuv422_is_uyvy() -> None:
    """ROS 1's ``yuv422`` is UYVY (image_encodings.h): bytes U Y0 V Y1. Neutral chroma
    (128) and luma 16 / 235 (BT.601 video range) give black then white; read as YUYV the
    same bytes would give colours."""
    pair = bytes([128, 16, 128, 235])
    got = image_to_bgr("yuv422", 2, 1, 4, pair)
    assert got[0, 0].tolist() == [0, 0, 0] and got[0, 1].tolist() == [255, 255, 255]
    yuyv = image_to_bgr("yuv422_yuy2", 2, 1, 4, bytes([16, 128, 235, 128]))
    assert np.array_equal(yuyv, got)
    wrong = image_to_bgr("yuv422_yuy2", 2, 1, 4, pair)
    assert not np.array_equal(wrong, got)


def test_padded_rows_and_round_trips() -> None:
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, (4, 6, 3), dtype=np.uint8)
    w, h, step, data = bgr_to_image(img, "bgr8")
    padded = b"".join(data[r * step:(r + 1) * step] + b"\0\0" for r in range(h))
    assert np.array_equal(image_to_bgr("bgr8", w, h, step + 2, padded), img)
    for enc in ("rgb8", "bgra8", "rgba8", "8UC3"):
        w, h, step, data = bgr_to_image(img, enc)
        assert step == w * ENCODINGS[enc]
        assert np.array_equal(image_to_bgr(enc, w, h, step, data), img), enc
    flat = np.full((2, 4, 3), (40, 120, 200), dtype=np.uint8)  # no chroma detail to lose
    for enc in ("yuv422", "yuv422_yuy2"):
        back = image_to_bgr(enc, *bgr_to_image(flat, enc))
        assert np.abs(back.astype(int) - flat.astype(int)).max() <= 2, enc


def test_compressed_png_is_lossless() -> None:
    import cv2

    img = np.random.default_rng(1).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    ok, data = cv2.imencode(".png", img)
    assert ok and np.array_equal(compressed_to_bgr("png", data.tobytes()), img)


def test_bad_images() -> None:
    with pytest.raises(WithmeError, match=r"unsupported image encoding '16UC1'; expected one "
                       r"of bgr8, 8UC3, rgb8"):
        image_to_bgr("16UC1", 2, 2, 4, bytes(8))
    with pytest.raises(WithmeError, match=r"truncated bgr8 image: 5 bytes for 2 rows of 3"):
        image_to_bgr("bgr8", 1, 2, 3, bytes(5))
    with pytest.raises(WithmeError, match=r"invalid rgb8 image: 2x1 pixels with 3 bytes a row"):
        image_to_bgr("rgb8", 2, 1, 3, bytes(3))
    with pytest.raises(WithmeError, match=r"compressed image \(jpeg\) could not be decoded"):
        compressed_to_bgr("jpeg", b"not a jpeg")
    with pytest.raises(WithmeError, match="even image width"):
        bgr_to_image(np.zeros((1, 3, 3), np.uint8), "yuv422")


def test_an_image_beyond_8k_rgb16_is_refused_before_its_data_is_read() -> None:
    """A declared 10,000 x 10,000 bgr8 image (300 MB) with 12 bytes of data: the size is
    refused, not reported as truncated data (which would have meant reading it first)."""
    assert MAX_IMAGE_BYTES == 7680 * 4320 * 6
    with pytest.raises(WithmeError, match=r"a bgr8 image of 10000x10000 pixels and 30000 bytes "
                                          r"a row of 300,000,000 bytes is larger than the "
                                          r"largest image withme reads \(199,065,600 bytes"):
        image_to_bgr("bgr8", 10_000, 10_000, 30_000, bytes(12))
    # a huge step on one row is the same
    with pytest.raises(WithmeError, match=r"a mono8 image of 1x1 pixels and 4294967295 bytes a "
                                          r"row of 4,294,967,295 bytes is larger"):
        image_to_bgr("mono8", 1, 1, 2**32 - 1, bytes(1))
    # 8K at 16 bits a channel is the cap itself: an 8K rgba8 image with a padded row passes
    # the size check (and then stops at its 4 bytes of data)
    with pytest.raises(WithmeError, match=r"truncated rgba8 image: 4 bytes for 4320 rows"):
        image_to_bgr("rgba8", 7680, 4320, 7680 * 6, bytes(4))


def test_data_longer_than_its_rows_is_refused() -> None:
    """Rows padded by 2 bytes but a step that says they are not: read with the declared step,
    the image came out sheared, silently."""
    img = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    w, h, step, data = bgr_to_image(img, "bgr8")
    padded = b"".join(data[r * step:(r + 1) * step] + b"\0\0" for r in range(h))
    with pytest.raises(WithmeError, match=r"invalid bgr8 image: 80 bytes of data for 4 rows of "
                                          r"18 bytes \(72\): its step or height is wrong"):
        image_to_bgr("bgr8", w, h, step, padded)
    assert np.array_equal(image_to_bgr("bgr8", w, h, step + 2, padded), img)


@pytest.mark.parametrize(("side", "message"), [
    (8200, r"a compressed image \(png\) of 8200x8200 pixels, decoded to BGR, of 201,720,000 "
           r"bytes is larger than the largest image"),
    (20_000, r"a compressed image \(png\): Image size \(400000000 pixels\) exceeds limit"),
])
def test_a_compressed_image_too_large_once_decoded_is_refused(side: int, message: str) -> None:
    """A PNG of zeros is a few kB whatever its size: its header's size is checked before
    OpenCV allocates the pixels."""
    import cv2

    ok, data = cv2.imencode(".png", np.zeros((side, side), np.uint8))
    assert ok and data.size < 1 << 20
    with pytest.raises(WithmeError, match=message):
        compressed_to_bgr("png", data.tobytes())
    with pytest.raises(WithmeError, match=r"a compressed image \(jpeg\) of 199,065,601 bytes is "
                                          r"larger than the largest image"):
        compressed_to_bgr("jpeg", bytes(MAX_IMAGE_BYTES + 1))


def test_camera_info() -> None:
    cam = camera_from_info([500, 0, 320, 0, 510, 180, 0, 0, 1], [0.1, 0, 0, 0, 0], 640, 360)
    assert (cam.fx, cam.fy, cam.cx, cam.cy, cam.width) == (500, 510, 320, 180, 640)
    assert cam.dist[0] == pytest.approx(0.1)
    assert camera_from_info([500, 0, 320, 0, 500, 180, 0, 0, 1], [], 640, 360).dist.size == 5
    with pytest.raises(WithmeError, match="camera_info has no calibration"):
        camera_from_info([0] * 9, [], 640, 360)
