"""dlib's face-recognition ResNet, read from its model file and run with numpy.

dlib's ``face_recognition_model_v1`` computes a 128-D face descriptor with a 29-layer ResNet
(``dlib_face_recognition_resnet_model_v1.dat``, from ``face-recognition-models``). The
``dlib-bin`` wheel is built without a BLAS, and one descriptor costs 86-94 ms of CPU
there; the same network as im2col products on numpy's OpenBLAS costs about 14 ms
(``benchmarks/descriptor_speed.py``, one thread, on this project's 2-core machine), and
its descriptors differ from dlib's by less than 1e-6 per component (``tests/
test_dlibresnet.py`` compares them with dlib's own on real faces and on noise, to 1e-5).

:class:`ResNet` reads the file as dlib serializes it (innermost layer first: the input
layer's mean colour, then each ``con``, ``affine``, ``relu``, pooling, ``add_prev`` and the
last ``fc``; tensors are little-endian float32, integers dlib's variable-length ones) and
checks that it is that architecture: ``con`` 7x7/2, max-pool 3x3/2, then residual blocks
``con 3x3 (stride 1 or 2), affine, relu, con 3x3, affine, [avg-pool 2x2/2 of the block's
input], add, relu``, a global average and a 128-output ``fc`` without bias. Anything else
(another dlib network, a cut or altered file) is a :class:`~withme.errors.WithmeError`
naming the file and the byte where reading stopped.

The arithmetic is dlib's: the input is ``(rgb - mean) / 256``; each ``affine`` (a batch
norm frozen at training) scales and shifts the output of its ``con`` (folded into the
convolution's weights here); a shortcut whose shape differs from its block's output is
added where both exist, zero elsewhere, as dlib's ``add_prev`` does.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from withme.errors import BackendUnavailable, WithmeError

F32 = NDArray[np.float32]

#: The layer names (dlib's serialization versions) this reader understands.
_LAYERS = ("con_4", "affine_", "relu_", "max_pool_2", "avg_pool_2", "add_prev_", "fc_2",
           "input_rgb_image_sized")
_NAME = re.compile(rb"\x01([\x04-\x15])(" + b"|".join(n.encode() for n in _LAYERS) + rb")")
#: The side of the face chip the network takes (pixels).
CHIP_SIZE = 150


class _Reader:
    """dlib's serialization of the items in these files, from byte ``pos`` of ``data``."""

    def __init__(self, data: bytes, pos: int) -> None:
        self.data, self.pos = data, pos

    def integer(self) -> int:
        """dlib's integer: a byte with the length (low nibble) and sign (0x80), then the
        magnitude in that many little-endian bytes."""
        if self.pos >= len(self.data):
            raise ValueError("the file ends")
        head = self.data[self.pos]
        n = head & 0x0F
        if n == 0 or n > 8 or head & 0x70 or self.pos + 1 + n > len(self.data):
            raise ValueError("not an integer")
        value = int.from_bytes(self.data[self.pos + 1 : self.pos + 1 + n], "little")
        self.pos += 1 + n
        return -value if head & 0x80 else value

    def real(self) -> float:
        """dlib's floating-point number: mantissa and binary exponent, two integers."""
        mantissa, exponent = self.integer(), self.integer()
        if not -1100 < exponent < 1100:
            raise ValueError("not a number")
        return float(mantissa) * 2.0**exponent

    def tensor(self) -> tuple[tuple[int, ...], F32]:
        """A tensor: version 2, four dimensions, then float32 values."""
        if self.integer() != 2:
            raise ValueError("not a tensor (version)")
        dims = tuple(self.integer() for _ in range(4))
        if any(d < 0 or d > 1 << 20 for d in dims):
            raise ValueError("not a tensor (dimensions)")
        count = int(np.prod(dims, dtype=np.int64))
        if self.pos + 4 * count > len(self.data):
            raise ValueError("the file ends inside a tensor")
        values = np.frombuffer(self.data, "<f4", count, self.pos).astype(np.float32)
        self.pos += 4 * count
        if not np.isfinite(values).all():
            raise ValueError("a tensor holds values that are not finite")
        return dims, values


@dataclass(frozen=True)
class _Conv:
    """A convolution with its ``affine`` folded in: weights (kh * kw * C, F) for an im2col
    matrix of (rows, kh, kw, C) patches, bias (F,), stride, padding and kernel size."""

    weights: F32
    bias: F32
    stride: int
    padding: int
    kernel: int


@dataclass(frozen=True)
class _Block:
    """A residual block: two convolutions; ``pooled``: the shortcut is the 2x2/2 average of
    the block's input (the block halves the size)."""

    first: _Conv
    second: _Conv
    pooled: bool


def _layers(data: bytes) -> list[tuple[str, int, _Reader]]:
    """Every layer header in the file, in order: (name, offset, reader after the name)."""
    out = []
    for m in _NAME.finditer(data):
        name = m.group(2).decode("ascii")
        if m.group(1)[0] == len(name):
            out.append((name, m.start(), _Reader(data, m.end())))
    return out


def _conv(reader: _Reader) -> tuple[NDArray[np.float32], NDArray[np.float32], int, int]:
    """A ``con_4`` layer: weights (F, C, kh, kw), bias (F,), stride, padding (square)."""
    _dims, params = reader.tensor()
    filters, rows, cols = reader.integer(), reader.integer(), reader.integer()
    stride_y, stride_x = reader.integer(), reader.integer()
    pad_y, pad_x = reader.integer(), reader.integer()
    if (filters < 1 or rows != cols or stride_y != stride_x or pad_y != pad_x
            or rows < 1 or (params.size - filters) % (filters * rows * cols)):
        raise ValueError("a convolution of an unexpected shape")
    channels = (params.size - filters) // (filters * rows * cols)
    n = filters * channels * rows * cols
    return params[:n].reshape(filters, channels, rows, cols), params[n:], stride_y, pad_y


def _pool(reader: _Reader) -> tuple[int, int, int]:
    """A pooling layer: window, stride, padding (square)."""
    rows, cols = reader.integer(), reader.integer()
    stride_y, stride_x = reader.integer(), reader.integer()
    pad_y, pad_x = reader.integer(), reader.integer()
    if rows != cols or stride_y != stride_x or pad_y != pad_x:
        raise ValueError("a pooling layer of an unexpected shape")
    return rows, stride_y, pad_y


class ResNet:
    """dlib's face-recognition ResNet (see the module docstring). ``descriptor(chip)``: the
    128-D descriptor of a 150x150 RGB face chip as dlib's ``get_face_chip`` cuts it."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            data = self.path.read_bytes()
        except OSError as e:
            raise BackendUnavailable(
                f"{self.path}: cannot read the face-recognition model ({e.strerror or e})."
            ) from None
        layers = _layers(data)
        self._offset = 0  # where the layer being read starts (for the error; 0: none)
        try:
            self._read(layers)
            # one run on a grey chip: shapes that read well but do not fit together (a
            # kernel larger than its input, ...) fail here, not on the first face
            self._offset = 0
            with np.errstate(all="ignore"):
                test = self._forward(np.full((CHIP_SIZE, CHIP_SIZE, 3), 128, np.uint8))
            if not np.isfinite(test).all():
                raise ValueError("values that are not finite on a grey face chip")
        except (ValueError, IndexError) as e:
            where = f" (the layer at byte {self._offset})" if self._offset else ""
            raise BackendUnavailable(
                f"{self.path}: not dlib's face-recognition ResNet "
                f"(dlib_face_recognition_resnet_model_v1.dat) or a damaged copy of it: "
                f"{e}{where}."
            ) from None

    def _read(self, layers: list[tuple[str, int, _Reader]]) -> None:
        if not layers or layers[0][0] != "input_rgb_image_sized":
            raise ValueError("no input layer at the start")
        reader = layers[0][2]
        self._offset = layers[0][1]
        self.mean = np.array([reader.real(), reader.real(), reader.real()], np.float32)
        if not ((self.mean >= 0) & (self.mean <= 255)).all():
            raise ValueError("an input mean colour outside 0-255")
        if (reader.integer(), reader.integer()) != (CHIP_SIZE, CHIP_SIZE):
            raise ValueError(f"an input size other than {CHIP_SIZE}x{CHIP_SIZE}")
        k = 1

        def take(*expected: str) -> _Reader:
            nonlocal k
            if k >= len(layers) or layers[k][0] not in expected:
                got = layers[k][0] if k < len(layers) else "the end of the file"
                raise ValueError(f"layer {k}: {' or '.join(expected)} expected, {got} found")
            self._offset = layers[k][1]
            k += 1
            return layers[k - 1][2]

        def conv_affine() -> _Conv:
            weights, bias, stride, pad = _conv(take("con_4"))
            _dims, params = take("affine_").tensor()
            if params.size != 2 * weights.shape[0]:
                raise ValueError(f"layer {k - 1}: an affine layer of the wrong size")
            gamma, beta = params[: weights.shape[0]], params[weights.shape[0] :]
            f, c, kh, kw = weights.shape
            folded = (weights * gamma[:, None, None, None]).transpose(2, 3, 1, 0)
            return _Conv(np.ascontiguousarray(folded.reshape(kh * kw * c, f)),
                         (bias * gamma + beta).astype(np.float32), stride, pad, kh)

        self.stem = conv_affine()
        if self.stem.weights.shape[0] != 3 * self.stem.kernel**2:
            raise ValueError("a first convolution that does not take RGB")
        take("relu_")
        self.stem_pool = _pool(take("max_pool_2"))
        self.blocks: list[_Block] = []
        channels = self.stem.weights.shape[1]
        while k < len(layers) and layers[k][0] == "con_4":
            first = conv_affine()
            take("relu_")
            second = conv_affine()
            pooled = layers[k][0] == "avg_pool_2" if k < len(layers) else False
            if pooled and _pool(take("avg_pool_2")) != (2, 2, 0):
                raise ValueError(f"layer {k - 1}: a shortcut pooling other than 2x2/2")
            take("add_prev_")
            take("relu_")
            if (first.weights.shape[0] != channels * first.kernel**2
                    or second.weights.shape[0] != second.kernel**2 * first.weights.shape[1]
                    or second.weights.shape[1] != first.weights.shape[1]
                    or pooled != (first.stride == 2)):
                raise ValueError(f"layer {k - 1}: a residual block of inconsistent shapes")
            channels = second.weights.shape[1]
            self.blocks.append(_Block(first, second, pooled))
        if _pool(take("avg_pool_2")) != (0, 1, 0):
            raise ValueError(f"layer {k - 1}: no global average before the last layer")
        reader = take("fc_2")
        outputs, inputs = reader.integer(), reader.integer()
        _dims, params = reader.tensor()
        if outputs != 128 or inputs != channels or params.size != inputs * outputs:
            raise ValueError(f"layer {k - 1}: a last layer other than 128 outputs without bias")
        if k != len(layers) or not self.blocks:
            raise ValueError("layers after the last one")
        self.fc = np.ascontiguousarray(params.reshape(inputs, outputs))

    @staticmethod
    def _apply(x: F32, conv: _Conv) -> F32:
        """One convolution (HWC in, HWC out) as an im2col product."""
        if conv.padding:
            p = conv.padding
            x = np.pad(x, ((p, p), (p, p), (0, 0)))
        k, s = conv.kernel, conv.stride
        patches = sliding_window_view(x, (k, k), axis=(0, 1))[::s, ::s]  # Ho, Wo, C, k, k
        rows, cols, channels = patches.shape[:3]
        im2col = patches.transpose(0, 1, 3, 4, 2).reshape(rows * cols, k * k * channels)
        y = im2col @ conv.weights
        y += conv.bias
        return y.reshape(rows, cols, -1)

    @staticmethod
    def _pooled(x: F32, window: int, stride: int, mean: bool) -> F32:
        win = sliding_window_view(x, (window, window), axis=(0, 1))[::stride, ::stride]
        return win.mean(axis=(3, 4), dtype=np.float32) if mean else win.max(axis=(3, 4))

    def descriptor(self, chip: NDArray[np.uint8]) -> NDArray[np.float64]:
        """The 128-D descriptor of a face chip (``CHIP_SIZE`` x ``CHIP_SIZE`` RGB, uint8)."""
        chip = np.asarray(chip)
        if chip.shape != (CHIP_SIZE, CHIP_SIZE, 3):
            raise WithmeError(f"Expected a {CHIP_SIZE}x{CHIP_SIZE} RGB face chip, but got "
                              f"an array of shape {chip.shape}.")
        with np.errstate(all="ignore"):  # an overflow is reported below, once
            out = self._forward(chip)
        if not np.isfinite(out).all():  # float32 overflow: weights no training gives
            raise BackendUnavailable(
                f"{self.path}: the face-recognition network gave values that "
                "are not finite: a damaged model file?"
            )
        return out

    def _forward(self, chip: NDArray[np.uint8]) -> NDArray[np.float64]:
        """The network on a checked chip (float32 inside, float64 out)."""
        x = (chip.astype(np.float32) - self.mean) * np.float32(1.0 / 256.0)
        x = self._apply(x, self.stem)
        np.maximum(x, 0.0, out=x)
        window, stride, pad = self.stem_pool
        if pad:
            x = np.pad(x, ((pad, pad), (pad, pad), (0, 0)), constant_values=-np.inf)
        x = self._pooled(x, window, stride, mean=False)
        for block in self.blocks:
            y = self._apply(x, block.first)
            np.maximum(y, 0.0, out=y)
            y = self._apply(y, block.second)
            shortcut = self._pooled(x, 2, 2, mean=True) if block.pooled else x
            if shortcut.shape == y.shape:
                y += shortcut
            else:  # dlib's add_prev: the sum where both exist, zero elsewhere
                size = tuple(max(a, b) for a, b in zip(y.shape, shortcut.shape, strict=True))
                out = np.zeros(size, np.float32)
                out[: y.shape[0], : y.shape[1], : y.shape[2]] += y
                out[: shortcut.shape[0], : shortcut.shape[1], : shortcut.shape[2]] += shortcut
                y = out
            np.maximum(y, 0.0, out=y)
            x = y
        pooled = x.mean(axis=(0, 1), dtype=np.float32)
        return np.asarray(pooled @ self.fc, dtype=np.float64)
