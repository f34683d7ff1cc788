"""dlib's face-recognition ResNet run with numpy: dlib's own descriptors, and bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from withme.errors import WithmeError

dlib = pytest.importorskip("dlib")
pytest.importorskip("face_recognition_models")

from withme.people.appearance import FaceDescriptor, descriptor_model_path  # noqa: E402
from withme.people.dlibresnet import ResNet  # noqa: E402

#: How far apart the two runtimes may be, per component (float32 sums in another order).
TOLERANCE = 1e-5


def _chips_of_image(bgr: np.ndarray) -> list[np.ndarray]:
    """The face chips of every face withme's estimator finds in an image."""
    from withme.pose import create_estimator

    model = FaceDescriptor(runtime="dlib")
    chips = [model.sample(bgr, pose) for pose in create_estimator("mesh").estimate(bgr)]
    return [c for c in chips if c is not None]


def test_descriptors_are_dlibs() -> None:
    """On a real face (scikit-image's astronaut, and shifted crops of it) and on noise, the
    numpy network gives dlib's descriptor to 1e-5 per component."""
    skimage_data = pytest.importorskip("skimage.data")
    bgr = np.ascontiguousarray(skimage_data.astronaut()[:, :, ::-1])
    chips = _chips_of_image(bgr)
    assert len(chips) == 1
    face = chips[0]
    chips += [np.roll(face, (dy, dx), axis=(0, 1)) for dy, dx in ((3, 0), (0, -4), (6, 6))]
    chips += [face[:, ::-1].copy()]  # the mirror image: the same person
    rng = np.random.default_rng(0)
    chips += [rng.integers(0, 256, (150, 150, 3), dtype=np.uint8) for _ in range(3)]
    chips += [np.zeros((150, 150, 3), np.uint8), np.full((150, 150, 3), 255, np.uint8)]
    fast, ref = FaceDescriptor(), FaceDescriptor(runtime="dlib")
    assert fast.runtime == "numpy"
    for chip in chips:
        got, want = fast.describe(chip), ref.describe(chip)
        assert got.shape == (128,) and got.dtype == np.float64
        np.testing.assert_allclose(got, want, rtol=0, atol=TOLERANCE)
    # and it is a face descriptor: the astronaut and her mirror image are one person,
    # noise is not her
    assert np.linalg.norm(fast.describe(face) - fast.describe(chips[4])) < 0.6
    assert np.linalg.norm(fast.describe(face) - fast.describe(chips[5])) > 0.6


def test_same_decisions_on_the_shared_faces(shared: Path) -> None:
    """Every pair of faces of the shared photos: the same distance to 1e-5 in both runtimes,
    so the same decision at dlib's 0.6."""
    import cv2

    chips = []
    for path in sorted((shared / "faces").glob("*.jpg")):
        image = cv2.imread(str(path))
        if image is not None:
            chips += _chips_of_image(image)
    assert len(chips) >= 20
    fast, ref = FaceDescriptor(), FaceDescriptor(runtime="dlib")
    a = np.array([fast.describe(c) for c in chips])
    b = np.array([ref.describe(c) for c in chips])
    np.testing.assert_allclose(a, b, rtol=0, atol=TOLERANCE)
    da = np.linalg.norm(a[:, None] - a[None], axis=2)
    db = np.linalg.norm(b[:, None] - b[None], axis=2)
    assert np.abs(da - db).max() < TOLERANCE
    assert ((da < 0.6) == (db < 0.6)).all()
    assert (db < 0.6).sum() > len(chips)  # some pairs of different photos are one person


def test_a_chip_of_another_shape_is_refused() -> None:
    net = ResNet(descriptor_model_path())
    with pytest.raises(WithmeError, match=r"150x150 RGB face chip.*shape \(100, 100, 3\)"):
        net.descriptor(np.zeros((100, 100, 3), np.uint8))


def test_unknown_runtime() -> None:
    with pytest.raises(WithmeError, match=r"Unknown descriptor runtime .gpu.*numpy, dlib"):
        FaceDescriptor(runtime="gpu")


@pytest.fixture(scope="module")
def model_bytes() -> bytes:
    return descriptor_model_path().read_bytes()


def _refused(tmp_path: Path, data: bytes, name: str = "model.dat") -> str:
    path = tmp_path / name
    path.write_bytes(data)
    with pytest.raises(WithmeError) as err:
        ResNet(path)
    assert str(path) in str(err.value)
    return str(err.value)


def test_bad_model_files(tmp_path: Path, model_bytes: bytes) -> None:
    """A cut copy, another dlib model, an empty file, a missing file, a NaN weight: each a
    clear error naming the file (and, inside the file, where reading stopped)."""
    msg = _refused(tmp_path, model_bytes[: len(model_bytes) // 2])
    assert "not dlib's face-recognition ResNet" in msg and "at byte" in msg
    from withme.pose.models import PREDICTOR_FILE, face_recognition_model_path

    predictor = face_recognition_model_path(PREDICTOR_FILE).read_bytes()
    assert "no input layer" in _refused(tmp_path, predictor[:2_000_000])
    assert "no input layer" in _refused(tmp_path, b"")
    with pytest.raises(WithmeError, match="cannot read the face-recognition model"):
        ResNet(tmp_path / "absent.dat")
    nan = bytearray(model_bytes)
    first_con = model_bytes.index(b"\x01\x05con_4")
    weights = first_con + 18  # name (7 bytes), tensor version (2), dims (3 + 2 + 2 + 2)
    assert model_bytes[first_con + 7 : weights] == b"\x01\x02\x02\x80\x12" + b"\x01\x01" * 3
    nan[weights + 20 : weights + 24] = np.float32(np.nan).tobytes()
    assert "not finite" in _refused(tmp_path, bytes(nan))


def test_mutated_layer_headers_never_crash(tmp_path: Path, model_bytes: bytes) -> None:
    """Random changes to the bytes that describe the layers (names, sizes, strides, counts)
    give a network or a WithmeError, never another exception; a network read from a
    changed file is checked for consistent shapes, so it still gives 128 numbers."""
    rng = np.random.default_rng(20261215)
    heads = [i for i in range(len(model_bytes) - 8) if model_bytes[i : i + 2] == b"\x01\x05"
             and model_bytes[i + 2 : i + 7] in (b"con_4", b"relu_")][:60]
    loaded = 0
    path = tmp_path / "mutated.dat"
    for _trial in range(24):
        data = bytearray(model_bytes)
        at = int(rng.choice(heads)) + int(rng.integers(0, 64))
        data[at] = int(rng.integers(0, 256))
        path.write_bytes(bytes(data))
        try:
            net = ResNet(path)
        except WithmeError as e:
            assert str(path) in str(e)
            continue
        loaded += 1
        out = net.descriptor(np.full((150, 150, 3), 128, np.uint8))
        assert out.shape == (128,)
    # with this seed 9 of the 24 changes broke a layer's description and were refused; the
    # others fell in the first weights after a header (a network, with one weight changed)
    assert 0 < loaded < 24
