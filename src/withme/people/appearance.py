"""What a face looks like, for re-identification, and where a video cuts to another shot.

* :class:`FaceDescriptor`: dlib's face-recognition ResNet
  (``dlib_face_recognition_resnet_model_v1.dat``, shipped by the PyPI package
  ``face-recognition-models``): a 128-D vector per face, from the 68 landmarks the pose
  estimator found (dlib aligns the face chip from them). dlib's authors give 0.6
  (Euclidean) as the distance below which two descriptors are the same person (99.38% on
  LFW); that is :data:`SAME_PERSON` here, chosen from that documentation, not from our
  data. The network runs in numpy (:mod:`withme.people.dlibresnet`: about 14 ms of CPU a
  descriptor, where ``dlib-bin``, built without a BLAS, takes about 90), or in dlib itself
  with ``runtime="dlib"``; the two give the same descriptors to 1e-6.
  :class:`~withme.people.identity.PersonTracker` cuts the face chip out when a face starts a new
  track and runs the network only when a comparison needs it.
* :class:`ShotCutDetector`: a cut is a frame whose 32x32 grey thumbnail (of a copy
  subsampled to about 64 pixels on its short side) correlates with the previous frame's by
  less than :data:`CUT_CORRELATION` (Pearson). 0.5 was chosen on the pyfeat clips, not on
  the Hamilton clip it is judged on: their one cut (``pyfeat_noface_face.mov``, frame 96)
  correlates at -0.32, their other frames at 0.94 or more (a woman turning her head and
  raising a hand over her face in the Pexels clip); 0.5 lies between.
"""

from __future__ import annotations

import importlib.util
import threading
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.errors import ConfigurationError, require_module

FloatArray = NDArray[np.float64]

#: dlib's documented threshold: descriptors nearer than this are the same person.
SAME_PERSON = 0.6
#: A frame whose thumbnail correlates less than this with the previous one is a cut.
CUT_CORRELATION = 0.5
MODEL_FILE = "dlib_face_recognition_resnet_model_v1.dat"
#: The aligned face chip the ResNet takes: side (pixels) and padding (dlib's defaults).
CHIP_SIZE = 150
CHIP_PADDING = 0.25
_LOCK = threading.Lock()
_MODELS: dict[str, Any] = {}


def descriptor_model_path() -> Path:
    """Path of dlib's face-recognition model shipped by ``face-recognition-models``."""
    from withme.pose.models import face_recognition_model_path

    return face_recognition_model_path(MODEL_FILE)


#: How the descriptor network runs: "numpy" (:mod:`withme.people.dlibresnet`) or "dlib".
RUNTIMES = ("numpy", "dlib")


class FaceDescriptor:
    """dlib's 128-D face descriptor of a face, from its 68 landmarks (see the module
    docstring). ``threshold``: the same-person distance. ``model``: the network's file
    (default: the one ``face-recognition-models`` ships), read once per process (0.06-0.08 s);
    ``runtime``: one of :data:`RUNTIMES`."""

    threshold = SAME_PERSON

    def __init__(self, model: str | Path | None = None, runtime: str = "numpy") -> None:
        require_module("dlib", "pose")
        import dlib

        if runtime not in RUNTIMES:
            raise ConfigurationError(
                f"Unknown descriptor runtime {runtime!r}; expected one of: {', '.join(RUNTIMES)}."
            )
        self.path = str(model) if model is not None else str(descriptor_model_path())
        self.runtime = runtime
        self._dlib = dlib
        key = f"{runtime}:{self.path}"
        with _LOCK:  # one copy per process, shared by every FaceDescriptor
            if key not in _MODELS:
                if runtime == "dlib":
                    _MODELS[key] = dlib.face_recognition_model_v1(self.path)
                else:
                    from withme.people.dlibresnet import ResNet

                    _MODELS[key] = ResNet(self.path)
        self._net = _MODELS[key]

    def sample(self, image: Any, pose: Any) -> NDArray[np.uint8] | None:
        """The face chip dlib describes (150x150 RGB, aligned from the 68 landmarks with
        dlib's padding 0.25: what ``compute_face_descriptor(image, shape)`` extracts), cut
        out of the BGR ``image`` (about 0.5 ms); ``None`` when the landmarks of ``pose``
        are not 68 finite points."""
        dlib = self._dlib
        pts = np.asarray(pose.landmarks, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] != 68 or not np.isfinite(pts).all():
            return None
        x0, y0 = pts.min(axis=0)
        x1, y1 = pts.max(axis=0)
        rect = dlib.rectangle(int(x0), int(y0), int(x1), int(y1))
        shape = dlib.full_object_detection(rect, [dlib.point(round(x), round(y)) for x, y in pts])
        import cv2

        rgb = cv2.cvtColor(np.asarray(image), cv2.COLOR_BGR2RGB)  # 0.02 ms; a copy of the
        # reversed view took 0.8 ms for a 640x360 frame
        return np.asarray(dlib.get_face_chip(rgb, shape, size=CHIP_SIZE, padding=CHIP_PADDING))

    def describe(self, sample: NDArray[np.uint8]) -> FloatArray:
        """The 128-D descriptor of a face chip from :meth:`sample` (the ResNet: about 14 ms,
        about 90 with ``runtime="dlib"``), dlib's descriptor of the face in the whole image (to
        1e-6; to the bit with ``runtime="dlib"``)."""
        if self.runtime == "dlib":
            return np.asarray(self._net.compute_face_descriptor(sample), dtype=np.float64)
        return np.asarray(self._net.descriptor(sample), dtype=np.float64)


def default_appearance() -> FaceDescriptor | None:
    """dlib's face descriptor when dlib and its model's package are installed, else
    ``None`` (re-identification by position only)."""
    if importlib.util.find_spec("dlib") is None:
        return None
    if importlib.util.find_spec("face_recognition_models") is None:
        return None
    return FaceDescriptor()  # a model file missing or damaged in the package is an error


class ShotCutDetector:
    """``is_cut(image)``: the frame correlates with the previous one (32x32 grey
    thumbnails, Pearson) by less than ``threshold``."""

    def __init__(self, threshold: float = CUT_CORRELATION) -> None:
        self.threshold = float(threshold)
        self._previous: FloatArray | None = None
        self.last_correlation = 1.0

    def is_cut(self, image: Any) -> bool:
        import cv2

        img = np.asarray(image)
        h, w = img.shape[:2]
        scale = 64.0 / max(min(h, w), 1)  # about 64 px on the short side, then averaged
        small = cv2.resize(img, (max(round(w * scale), 32), max(round(h * scale), 32)),
                           interpolation=cv2.INTER_NEAREST)
        grey = cv2.cvtColor(small, cv2.COLOR_BGR2GRAY) if small.ndim == 3 else small
        thumb = cv2.resize(grey, (32, 32), interpolation=cv2.INTER_AREA).astype(np.float64)
        thumb -= thumb.mean()
        norm = float(np.linalg.norm(thumb))
        previous, self._previous = self._previous, (thumb / norm if norm > 1e-6 else None)
        if previous is None or self._previous is None:
            self.last_correlation = 1.0
            return False
        self.last_correlation = float(np.sum(previous * self._previous))
        return self.last_correlation < self.threshold
