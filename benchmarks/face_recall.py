"""Faces found and ghost faces of the ``mesh`` method's face detection, on generated sets.

Usage: python benchmarks/face_recall.py [--candidates all] [--seed 20] [--why] [--sheet DIR]

Two sets are generated with a fixed seed (:data:`SEED`) from images that no head-pose
figure is judged on:

* the **recall set**: the choice half of the shared AFLW2000 images (``--subset choice`` of
  ``headpose_aflw.py``; the held-out half is never opened) and the shared group photos
  (``../shared/data/faces``, except ``dogs.jpg``), each as it is and made harder by one
  controlled variation at a time (:data:`VARIATIONS`): shrunk onto a larger generated
  background so that the faces are 20-40 pixels (the photos: halved), blurred, darkened,
  low contrast, JPEG quality 5-15, turned by 30-50 degrees, one face cut by the frame's
  edge (30-50 % of its width outside), mirrored. Strong yaw comes from the AFLW profiles
  themselves. A face is a box: the AFLW labels' 68 points (``pt3d_68``), and on the photos
  dlib's annotated boxes (the two XML files) plus the faces the default finds on the
  unchanged photo that no annotated box covers; each variation moves the boxes with the
  image. A face is found when a pose's box and the face's box each hold the other's centre.
* the **ghost set**: the frames without a face of the cut clips (frames 72-168 of
  ``pyfeat_face_noface.mov``, 0-95 of ``pyfeat_noface_face.mov``), each as a still, and
  generated faceless images: noise textures at four scales, skies with clouds and a word,
  pages of text, ``dogs.jpg``, and the group photos and AFLW choice images with every face
  box of the recall set (enlarged 1.6 times) filled with noise of the image's own colours.
  Every pose found there is a ghost.

Each candidate (:data:`CANDIDATES`) is a way of detecting faces on a still image; the
table gives the faces found on the recall set (AFLW-made, photo-made, all), the poses on
the recall set that match no face, the ghosts, and the wall time per image (it depends on
the machine's load). ``--why`` says for the first candidate where each missed face was
lost; ``--sheet DIR`` writes the ghost set's images with the ghosts drawn, to look at.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from headpose_aflw import LIMIT_DEG, held_out, load_labels  # noqa: E402
from withme.pose.base import box_of  # noqa: E402

SHARED = Path(__file__).resolve().parents[1].parent / "shared" / "data"
SEED = 20
#: The generated background's size (h, w) for the shrunk faces.
CANVAS = (480, 640)
#: Faceless frames of the cut clips: (file, first, last), frames numbered from 0.
CUT_CLIPS = (("pyfeat_face_noface.mov", 72, 168), ("pyfeat_noface_face.mov", 0, 95))
Image = NDArray[np.uint8]
Boxes = list[NDArray[np.float64]]  # each face: (n, 2) points whose box is the face's


@dataclass
class Sample:
    source: str  # "aflw", "photo" (recall), "clip", "generated", "blanked" (ghosts)
    name: str
    image: Image
    faces: Boxes


def corners(b: tuple[float, float, float, float]) -> NDArray[np.float64]:
    x, y, w, h = b
    return np.array([[x, y], [x + w, y], [x, y + h], [x + w, y + h]], dtype=np.float64)


def matches(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    """Whether each box holds the other's centre."""

    def holds(p: tuple[float, float, float, float], q: tuple[float, float, float, float]) -> bool:
        cx, cy = q[0] + q[2] / 2, q[1] + q[3] / 2
        return p[0] <= cx <= p[0] + p[2] and p[1] <= cy <= p[1] + p[3]

    return holds(a, b) and holds(b, a)


def background(rng: np.random.Generator, shape: tuple[int, int]) -> Image:
    """A faceless generated background: smooth coloured noise over a gradient."""
    import cv2

    h, w = shape
    low = cv2.resize(rng.uniform(40, 200, (h // 40 + 2, w // 40 + 2, 3)), (w, h),
                     interpolation=cv2.INTER_CUBIC)
    fine = cv2.GaussianBlur(rng.normal(0, 12, (h, w, 3)), (0, 0), 2)
    return np.clip(low + fine, 0, 255).astype(np.uint8)


def warp(img: Image, faces: Boxes, m: NDArray[np.float64], size: tuple[int, int],
         fill: Image | None = None) -> tuple[Image, Boxes]:
    """``img`` through the 2x3 map ``m`` into a (w, h) ``size`` image (outside: ``fill`` or
    grey), the faces' points with it."""
    import cv2

    out = cv2.warpAffine(img, m, size, flags=cv2.INTER_AREA if abs(np.linalg.det(m[:, :2])) < 1
                         else cv2.INTER_LINEAR, borderValue=(128, 128, 128))
    if fill is not None:
        inside = cv2.warpAffine(np.full(img.shape[:2], 255, np.uint8), m, size) > 127
        out = np.where(inside[..., None], out, fill)
    moved = [p @ m[:, :2].T + m[:, 2] for p in faces]
    return np.asarray(out, dtype=np.uint8), moved


def face_size(faces: Boxes) -> float:
    return float(np.median([max(box_of(p)[2:]) for p in faces]))


def v_small(img: Image, faces: Boxes, rng: np.random.Generator, src: str) -> tuple[Image, Boxes]:
    scale = rng.uniform(20, 40) / face_size(faces) if src == "aflw" else 0.5
    h, w = img.shape[:2]
    # the canvas holds the whole shrunk image (a halved large photo is larger than it)
    ch, cw = max(CANVAS[0], int(h * scale) + 1), max(CANVAS[1], int(w * scale) + 1)
    x = rng.uniform(0, max(1.0, cw - w * scale))
    y = rng.uniform(0, max(1.0, ch - h * scale))
    m = np.array([[scale, 0, x], [0, scale, y]])
    return warp(img, faces, m, (cw, ch), background(rng, (ch, cw)))


def v_blur(img: Image, faces: Boxes, rng: np.random.Generator, src: str) -> tuple[Image, Boxes]:
    import cv2

    sigma = rng.uniform(0.025, 0.05) * face_size(faces)
    return np.asarray(cv2.GaussianBlur(img, (0, 0), sigma), dtype=np.uint8), faces


def v_dark(img: Image, faces: Boxes, rng: np.random.Generator, src: str) -> tuple[Image, Boxes]:
    dark = img.astype(np.float64) * rng.uniform(0.12, 0.25) + rng.normal(0, 2.0, img.shape)
    return np.clip(dark, 0, 255).astype(np.uint8), faces


def v_contrast(img: Image, faces: Boxes, rng: np.random.Generator,
               src: str) -> tuple[Image, Boxes]:
    flat = 128 + (img.astype(np.float64) - 128) * rng.uniform(0.15, 0.3)
    return np.clip(flat, 0, 255).astype(np.uint8), faces


def v_jpeg(img: Image, faces: Boxes, rng: np.random.Generator, src: str) -> tuple[Image, Boxes]:
    import cv2

    q = int(rng.integers(5, 16))
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, q])
    assert ok
    return np.asarray(cv2.imdecode(buf, cv2.IMREAD_COLOR), dtype=np.uint8), faces


def v_rotate(img: Image, faces: Boxes, rng: np.random.Generator,
             src: str) -> tuple[Image, Boxes]:
    import cv2

    h, w = img.shape[:2]
    angle = float(rng.uniform(30, 50) * rng.choice([-1, 1]))
    m = cv2.getRotationMatrix2D(((w - 1) / 2, (h - 1) / 2), angle, 1.0)
    c, s = abs(m[0, 0]), abs(m[0, 1])
    nw, nh = int(h * s + w * c), int(h * c + w * s)
    m[0, 2] += (nw - w) / 2
    m[1, 2] += (nh - h) / 2
    return warp(img, faces, m, (nw, nh))


def v_edge(img: Image, faces: Boxes, rng: np.random.Generator, src: str) -> tuple[Image, Boxes]:
    h, w = img.shape[:2]
    target = box_of(faces[int(rng.integers(len(faces)))])
    cut = rng.uniform(0.3, 0.5)
    side = int(rng.integers(4))
    x0, y0, x1, y1 = 0, 0, w, h
    if side == 0:
        x0 = int(target[0] + cut * target[2])
    elif side == 1:
        x1 = int(target[0] + (1 - cut) * target[2])
    elif side == 2:
        y0 = int(target[1] + cut * target[3])
    else:
        y1 = int(target[1] + (1 - cut) * target[3])
    out = np.ascontiguousarray(img[y0:y1, x0:x1])
    kept = []
    for p in faces:
        q = p - (x0, y0)
        bx, by, bw, bh = box_of(q)
        vis = max(0.0, min(bx + bw, x1 - x0) - max(bx, 0.0)) * max(
            0.0, min(by + bh, y1 - y0) - max(by, 0.0))
        if vis >= 0.5 * bw * bh:
            kept.append(q)
    return out, kept


def v_mirror(img: Image, faces: Boxes, rng: np.random.Generator,
             src: str) -> tuple[Image, Boxes]:
    w = img.shape[1]
    return np.ascontiguousarray(img[:, ::-1]), [np.column_stack([w - 1 - p[:, 0], p[:, 1]])
                                                for p in faces]


Variation = Callable[[Image, Boxes, np.random.Generator, str], tuple[Image, Boxes]]
VARIATIONS: dict[str, Variation] = {
    "small": v_small, "blur": v_blur, "dark": v_dark, "contrast": v_contrast,
    "jpeg": v_jpeg, "rotate": v_rotate, "edge": v_edge, "mirror": v_mirror,
}


def aflw_choice(folder: Path) -> Iterator[tuple[str, Image, Boxes]]:
    """The choice half of the AFLW images within the benchmark's angle limit, with the
    face's 68 labelled points (the held-out images are never read)."""
    import cv2
    import scipy.io

    for path in sorted((folder / "images").glob("*.jpg")):
        if held_out(path.name):
            continue
        label = folder / "labels" / (path.stem + ".mat")
        if max(abs(a) for a in load_labels(label)) > LIMIT_DEG:
            continue
        pts = np.asarray(scipy.io.loadmat(str(label))["pt3d_68"], dtype=np.float64)[:2].T
        yield path.name, np.asarray(cv2.imread(str(path)), dtype=np.uint8), [pts]


def annotated_boxes(folder: Path) -> dict[str, list[tuple[float, float, float, float]]]:
    out: dict[str, list[tuple[float, float, float, float]]] = {}
    for name in ("training_with_face_landmarks.xml", "testing_with_face_landmarks.xml"):
        for im in ET.parse(folder / name).getroot().iter("image"):
            out[im.get("file", "")] = [
                tuple(float(b.get(k, 0)) for k in ("left", "top", "width", "height"))  # type: ignore[misc]
                for b in im.findall("box")
            ]
    return out


def photos(folder: Path) -> Iterator[tuple[str, Image, Boxes]]:
    """The group photos with their faces: dlib's annotated boxes, plus the poses the
    default finds on the unchanged photo where no annotated box is."""
    import cv2

    from withme.pose import create_estimator

    est = create_estimator("mesh", max_faces=50)
    notes = annotated_boxes(folder)
    for path in sorted(folder.glob("*.jpg")):
        if path.name == "dogs.jpg":
            continue
        img = np.asarray(cv2.imread(str(path)), dtype=np.uint8)
        boxes = list(notes.get(path.name, []))
        for p in est.estimate(img):
            if not any(matches(p.box, b) for b in boxes):
                boxes.append(p.box)
        yield path.name, img, [corners(b) for b in boxes]


def blank(img: Image, faces: Boxes, rng: np.random.Generator) -> Image:
    """The image with each face box, enlarged 1.6 times, filled with blurred noise of the
    image's own mean colour and spread."""
    import cv2

    out = img.astype(np.float64).copy()
    h, w = img.shape[:2]
    mean, std = img.reshape(-1, 3).mean(axis=0), img.reshape(-1, 3).std(axis=0)
    for p in faces:
        x, y, bw, bh = box_of(p)
        cx, cy, s = x + bw / 2, y + bh / 2, 0.8 * max(bw, bh)
        x0, x1 = int(max(0, cx - s)), int(min(w, cx + s + 1))
        y0, y1 = int(max(0, cy - s * 1.1)), int(min(h, cy + s * 1.2 + 1))
        if x1 <= x0 or y1 <= y0:
            continue
        noise = cv2.GaussianBlur(rng.normal(0, 1, (y1 - y0, x1 - x0, 3)), (0, 0), 3)
        out[y0:y1, x0:x1] = mean + noise / max(noise.std(), 1e-9) * std * 0.5
    return np.clip(out, 0, 255).astype(np.uint8)


def recall_set(shared: Path, rng: np.random.Generator) -> list[Sample]:
    out = []
    bases = [("aflw", *a) for a in aflw_choice(shared / "aflw2000")]
    bases += [("photo", *p) for p in photos(shared / "faces")]
    for src, name, img, faces in bases:
        out.append(Sample(src, f"{name} none", img, faces))
        for vname, vary in VARIATIONS.items():
            vimg, vfaces = vary(img, faces, rng, src)
            out.append(Sample(src, f"{name} {vname}", vimg, vfaces))
    return out


def sky(rng: np.random.Generator, word: str) -> Image:
    import cv2

    h, w = CANVAS
    ramp = np.linspace(0.0, 1.0, h)[:, None, None]
    top, bottom = rng.uniform(40, 220, 3), rng.uniform(120, 255, 3)
    img = (top * (1 - ramp) + bottom * ramp) * np.ones((1, w, 1))
    clouds = cv2.resize(cv2.GaussianBlur(rng.normal(0, 1, (h // 8, w // 8)), (0, 0), 3), (w, h))
    img = np.clip(img + 90.0 * (clouds[..., None] > 0.3), 0, 255).astype(np.uint8)
    scale = float(rng.uniform(1.5, 4.0))
    org = (int(rng.uniform(10, w // 3)), int(rng.uniform(h // 4, 3 * h // 4)))
    colour = tuple(int(c) for c in rng.uniform(0, 255, 3))
    cv2.putText(img, word, org, cv2.FONT_HERSHEY_DUPLEX, scale, colour, int(4 * scale),
                cv2.LINE_AA)
    return img


def page(rng: np.random.Generator) -> Image:
    import cv2

    h, w = CANVAS
    img = np.full((h, w, 3), rng.uniform(180, 255), np.uint8)
    words = ("attention", "with", "me", "robot", "child", "the", "of", "a", "focus", "gaze",
             "OO", "o o", "(o)", "88", "@@")
    y = 30
    while y < h:
        line = " ".join(str(rng.choice(words)) for _ in range(6))
        cv2.putText(img, line, (10, y), int(rng.choice([0, 2, 3, 4])), float(rng.uniform(0.6, 1.6)),
                    (0, 0, 0), int(rng.integers(1, 4)), cv2.LINE_AA)
        y += int(rng.uniform(25, 60))
    return img


def texture(rng: np.random.Generator, scale: float, colour: bool) -> Image:
    import cv2

    h, w = CANVAS
    n = rng.normal(0, 1, (h, w, 3 if colour else 1))
    n = cv2.GaussianBlur(n, (0, 0), scale) if scale > 0 else n
    n = n.reshape(h, w, -1)
    n = (n - n.mean()) / max(float(n.std()), 1e-9)
    return np.clip(128 + 50 * n * np.ones((1, 1, 3)), 0, 255).astype(np.uint8)


def clip_frames(videos: Path) -> Iterator[tuple[str, Image]]:
    import cv2

    for name, first, last in CUT_CLIPS:
        cap = cv2.VideoCapture(str(videos / name))
        k = 0
        while k <= last:
            ok, frame = cap.read()
            if not ok:
                break
            if k >= first:
                yield f"{name}:{k}", np.asarray(frame, dtype=np.uint8)
            k += 1
        cap.release()


def ghost_set(shared: Path, recall: list[Sample], rng: np.random.Generator) -> list[Sample]:
    import cv2

    out = [Sample("clip", n, img, []) for n, img in clip_frames(shared / "videos")]
    for scale in (0, 2, 8, 32):
        for colour in (False, True):
            out.append(Sample("generated", f"noise {scale} {colour}",
                              texture(rng, scale, colour), []))
    for word in ("withme", "HELLO", "Ouch!", "the end", "OO", "robot"):
        out.append(Sample("generated", f"sky {word}", sky(rng, word), []))
    for k in range(4):
        out.append(Sample("generated", f"page {k}", page(rng), []))
    dogs = cv2.imread(str(shared / "faces" / "dogs.jpg"))
    if dogs is not None:
        out.append(Sample("generated", "dogs.jpg", np.asarray(dogs, dtype=np.uint8), []))
    for s in recall:
        if s.name.endswith(" none"):
            out.append(Sample("blanked", s.name.replace(" none", " blanked"),
                              blank(s.image, s.faces, rng), []))
    return out


# --- candidates -------------------------------------------------------------------------


def _mesh(**options: Any) -> Any:
    from withme.pose import create_estimator

    return create_estimator("mesh", max_faces=50, **options)


def before_class() -> type:
    """The default before the short-range detector's crops of faces that the full-range
    one found too were tried (those detections were dropped); every other candidate but
    the last was measured against it."""
    from withme.pose.facemesh import DETECTOR_SIZE, NMS_IOU
    from withme.pose.mesh import MeshEstimator
    from withme.pose.tracking import iou

    class Before(MeshEstimator):
        def _detect(self, rgb: Any, still: bool, far: bool = True, bgr: bool = False) -> Any:
            side = max(rgb.shape[:2])
            tile = side // 2 if still and side > 2 * DETECTOR_SIZE else None
            found = self.detector.detect(rgb, tile, bgr=bgr) if far else []
            return found + [d for d in self.near_detector.detect(rgb, bgr=bgr)
                            if all(iou(d.box, f.box) <= NMS_IOU for f in found)]

    return Before


def before(far_score: float | None = None) -> Callable[[], Any]:
    """:func:`before_class`, with the full-range detector's threshold ``far_score``."""

    def make() -> Any:
        est = before_class()(max_faces=50)
        if far_score is not None:
            est.detector.min_score = far_score
        return est

    return make


def zoom_tiles(zoom: int, near: bool = False) -> Callable[[], Any]:
    """Still images: the full-range detector (and with ``near`` the short-range one) also on
    half-overlapping tiles of 1/``zoom`` of the long side, for images of at least twice
    the detector's input."""
    from withme.pose.facemesh import DETECTOR_SIZE, NMS_IOU
    from withme.pose.tracking import iou

    class Zoom(before_class()):  # type: ignore[misc]
        def _detect(self, rgb: Any, still: bool, far: bool = True, bgr: bool = False) -> Any:
            found = super()._detect(rgb, still, far, bgr)
            side = max(rgb.shape[:2])
            if not still or side < 2 * DETECTOR_SIZE:
                return found
            net = self.near_detector if near else self.detector
            tiled = net.detect(rgb, side // zoom, bgr=bgr)
            return found + [d for d in tiled if all(iou(d.box, f.box) <= NMS_IOU for f in found)]

    def make() -> Any:
        return Zoom(max_faces=50)

    return make


def mirrored_look(now: bool = False) -> Callable[[], Any]:
    """The second look's best score on the crop and on the mirrored frame's crop, on
    :func:`before_class` (``now``: on the default of now)."""
    from withme.pose.mesh import MeshEstimator
    from withme.pose.meshmirror import MIRROR_MAP

    base = MeshEstimator if now else before_class()

    class MirrorLook(base):  # type: ignore[misc, valid-type]
        def face_check(self, rgb: Any, mesh: Any, bgr: bool = False) -> float:
            first = float(super().face_check(rgb, mesh, bgr))
            flipped = np.ascontiguousarray(rgb[:, ::-1])
            m2 = np.array(mesh, dtype=np.float64)
            m2[:, 0] = rgb.shape[1] - 1 - m2[:, 0]
            return max(first, float(super().face_check(flipped, m2[MIRROR_MAP], bgr)))

    def make() -> Any:
        return MirrorLook(max_faces=50)

    return make


CANDIDATES: dict[str, Callable[[], Any]] = {
    "before (full-range 0.5)": before(),
    "full-range 0.4": before(0.4),
    "full-range 0.3": before(0.3),
    "**both detectors' crops tried (the default now)**": _mesh,
    "tiles of 1/3 of the side (3x zoom)": zoom_tiles(3),
    "short-range also on the 1/2 tiles": zoom_tiles(2, near=True),
    "second look also on the mirrored frame": mirrored_look(),
    "both detectors' crops + mirrored second look": mirrored_look(now=True),
}


def run(est: Any, samples: list[Sample]) -> tuple[list[int], list[int], float]:
    """Per sample: faces found, poses matching no face; total seconds."""
    found, other = [], []
    t = 0.0
    for s in samples:
        t0 = time.perf_counter()
        poses = est.estimate(s.image)
        t += time.perf_counter() - t0
        hit = [any(matches(p.box, box_of(f)) for p in poses) for f in s.faces]
        found.append(sum(hit))
        other.append(sum(not any(matches(p.box, box_of(f)) for f in s.faces) for p in poses))
    return found, other, t


def why_missed(est: Any, s: Sample, face: NDArray[np.float64]) -> str:
    """Where the default loses a face: no detection, mesh presence, second look, fit."""
    from withme.pose.base import to_rgb

    rgb = to_rgb(s.image)
    target = box_of(face)
    dets = [d for d in est._detect(rgb, True) if matches(d.box, target)]
    if not dets:
        return "no detection"
    camera = est.camera_for(s.image)
    reasons = []
    for d in dets:
        roi = est.detector.roi(d)
        mesh, presence = est.landmarker.mesh(rgb, roi)
        if presence < est.min_presence[1]:
            reasons.append("presence")
        elif est.face_check(rgb, mesh) < est.min_face_check:
            reasons.append("second look")
        elif not est._mesh_at(rgb, roi, 0.0, camera)[0].fit.plausible():
            reasons.append("fit implausible")
        else:
            reasons.append("kept (skipped as another face)")
    return " / ".join(sorted(set(reasons)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shared", type=Path, default=SHARED)
    parser.add_argument("--seed", type=int, default=SEED, help="of the generated sets")
    parser.add_argument("--candidates", default="all",
                        help="comma-separated indices into the candidates (0 = default)")
    parser.add_argument("--why", action="store_true", help="where the first candidate misses")
    parser.add_argument("--sheet", type=Path, help="write ghost images with ghosts here")
    args = parser.parse_args(argv)
    import cv2

    cv2.setNumThreads(1)
    if not (args.shared / "aflw2000").is_dir():
        sys.exit(f"error: {args.shared}: no aflw2000 folder (the shared data)")
    rng = np.random.default_rng(args.seed)
    recall = recall_set(args.shared, rng)
    ghosts = ghost_set(args.shared, recall, rng)
    names = list(CANDIDATES)
    if args.candidates != "all":
        names = [names[int(i)] for i in args.candidates.split(",")]
    n_aflw = sum(len(s.faces) for s in recall if s.source == "aflw")
    n_photo = sum(len(s.faces) for s in recall if s.source == "photo")
    print(f"recall set: {len(recall)} images, {n_aflw} AFLW-made faces, {n_photo} photo-made; "
          f"ghost set: {len(ghosts)} images ({sum(s.source == 'clip' for s in ghosts)} clip "
          f"frames); seed {args.seed}")
    print("| candidate | AFLW-made | photo-made | all | no face matched | ghosts | "
          "ms/image |\n|---|---:|---:|---:|---:|---:|---:|")
    for name in names:
        est = CANDIDATES[name]()
        found, other, t_r = run(est, recall)
        _, gother, t_g = run(est, ghosts)
        fa = sum(f for f, s in zip(found, recall, strict=True) if s.source == "aflw")
        fp = sum(f for f, s in zip(found, recall, strict=True) if s.source == "photo")
        ms = 1e3 * (t_r + t_g) / (len(recall) + len(ghosts))
        print(f"| {name} | {fa}/{n_aflw} | {fp}/{n_photo} | {fa + fp}/{n_aflw + n_photo} | "
              f"{sum(other)} | {sum(gother)} | {ms:.0f} |", flush=True)
        if args.why and name == names[0]:
            for s, f in zip(recall, found, strict=True):
                for face in s.faces:
                    if f < len(s.faces) and not any(
                        matches(p.box, box_of(face)) for p in est.estimate(s.image)
                    ):
                        print(f"  missed: {s.source} {s.name}: {why_missed(est, s, face)}")
        if args.sheet:
            args.sheet.mkdir(parents=True, exist_ok=True)
            for s, g in zip(ghosts, gother, strict=True):
                if g or s.source != "clip":
                    img = s.image.copy()
                    for p in est.estimate(s.image):
                        x, y, w, h = (int(v) for v in p.box)
                        cv2.rectangle(img, (x, y), (x + w, y + h), (0, 0, 255), 2)
                    tag = f"{list(CANDIDATES).index(name)}_" + s.name.replace(" ", "_").replace(
                        ":", "_")
                    cv2.imwrite(str(args.sheet / f"{tag}.jpg"), img)
    return 0


if __name__ == "__main__":
    sys.exit(main())
