"""Mirror symmetry of the head pose and the eye gaze: a check of the pose pipeline that
needs no labels.

Usage: python benchmarks/mirror_symmetry.py [--method mesh] [--frames 8] [--csv OUT]

For an image I and its horizontal mirror I' (``I[:, ::-1]``), seen by the same camera with
its principal point at the image's centre (``(w - 1) / 2``, ``(h - 1) / 2`` in OpenCV's pixel
coordinates, where integers are pixel centres and the mirror maps x to ``w - 1 - x``), a
correct estimator gives ``yaw' = -yaw``, ``roll' = -roll``, ``pitch' = pitch``, a face
mesh and iris points that are the mirror of the first ones, and an eye-in-head yaw
``e' = -e``, up to noise, without bias. Each face of I is paired with the face of I' whose
box centre is nearest the mirror of its own (within a quarter of its box width); the table
gives, per source and over all, the number of pairs and the mean (with its standard error)
of:

* ``yaw + yaw'``, ``roll + roll'``, ``pitch - pitch'`` (degrees, AFLW convention; pairs with one
  beyond 20 degrees are failures of one fit, counted apart and left out of the means);
* ``mesh x``: the mean x of the 468 mesh vertices in I plus that in I' minus ``w - 1``
  (pixels; the mesh is symmetric as a set, so its centroid mirrors), and the same in
  percent of the face box width;
* ``iris x``: the same for the two iris centres (pixels);
* ``eye yaw``: ``e + e'`` (degrees, :func:`withme.attention.eyes.eye_in_head` with each eye's view
  angles and the eyelid contour), on the pairs where both have eye weight > 0.

A second table (``mesh``) gives the same mirror sum for the box centres of the two face
detectors (whole-image pass), with the size of a detector input pixel in image pixels: a
network whose outputs are read in the wrong pixel convention is off by that much.

Sources (each skipped with a note when absent): the shared photos (``../shared/data/faces``),
``--frames`` evenly spaced frames of each shared video (``../shared/data/videos``), and the
generated faces of :mod:`withme.synthetic.session` (10 frames of
:func:`~withme.synthetic.session.demo_frames`,
12 of :func:`~withme.synthetic.session.two_person_video`). The AFLW2000 images are not used: they
are
the evaluation set of ``headpose_aflw.py``.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import math
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
#: Pairs whose yaw, roll or pitch asymmetry exceeds this (degrees) are failures of one of
#: the two fits (a profile meshed the wrong way, another face); counted apart.
GROSS_DEG = 20.0
COLUMNS = ("yaw+yaw'", "roll+roll'", "pitch-pitch'", "mesh x px", "mesh x %", "iris x px",
           "eye yaw")


def images(frames: int) -> Iterator[tuple[str, str, np.ndarray]]:
    """(source, name, BGR image) of every source that is present."""
    import cv2

    faces = SHARED / "faces"
    if faces.is_dir():
        for path in sorted(faces.glob("*.jpg")):
            img = cv2.imread(str(path))
            if img is not None:
                yield "photos", path.name, img
    else:
        print(f"photos skipped: {faces} not found")
    videos = SHARED / "videos"
    if videos.is_dir():
        for path in sorted(videos.iterdir()):
            if path.suffix.lower() not in (".mp4", ".mov", ".avi"):
                continue
            cap = cv2.VideoCapture(str(path))
            n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
            for k in np.linspace(0, max(n - 1, 0), frames).round().astype(int):
                cap.set(cv2.CAP_PROP_POS_FRAMES, int(k))
                ok, img = cap.read()
                if ok:
                    yield "video frames", f"{path.name}#{k}", img
            cap.release()
    else:
        print(f"video frames skipped: {videos} not found")
    from withme.synthetic.session import demo_frames, render_frame, two_person_video

    for k, _, img in demo_frames(60):
        if k % 6 == 0:
            yield "synthetic", f"demo#{k}", img
    video = two_person_video()
    seen: set[bytes] = set()
    for k in range(0, video.n, max(1, video.n // 24)):
        img = render_frame(video, k)
        key = hashlib.sha1(img.tobytes()).digest()
        if key not in seen:  # the heads stand still for seconds: the same frame once
            seen.add(key)
            yield "synthetic", f"two_person#{k}", img


def centre(box: tuple[float, float, float, float]) -> tuple[float, float]:
    return box[0] + box[2] / 2, box[1] + box[3] / 2


def eye_yaw(pose: Any) -> float | None:
    """The eye-in-head yaw (degrees) of a pose with iris points, None when its eyes have
    no weight."""
    from withme.attention.eyes import eye_in_head, eye_view_angles

    if pose.iris is None or pose.mesh is None:
        return None
    view = eye_view_angles(pose.rotation, pose.translation)
    est = eye_in_head(pose.mesh, pose.iris, view[:, 0], view[:, 1], eyelids=pose.eyelids)
    return float(est.yaw) if est.weight > 0 else None


def pairs(est: Any, img: np.ndarray) -> list[dict[str, Any]]:
    """One row per face of ``img`` paired with its mirror's face."""
    from withme.geometry.camera import CameraIntrinsics

    h, w = img.shape[:2]
    f = w / 2.0 / math.tan(math.radians(30.0))  # 60 degrees horizontally, as withme's default
    est.camera = CameraIntrinsics(f, f, (w - 1) / 2.0, (h - 1) / 2.0, np.zeros(5), w, h)
    poses = est.estimate(img)
    mirrored = est.estimate(np.ascontiguousarray(img[:, ::-1]))
    rows: list[dict[str, Any]] = []
    for p in poses:
        cx, cy = centre(p.box)
        best = min(mirrored, key=lambda q: math.dist(centre(q.box), (w - 1 - cx, cy)),
                   default=None)
        if best is None or math.dist(centre(best.box), (w - 1 - cx, cy)) > 0.25 * p.box[2]:
            continue
        (y1, p1, r1), (y2, p2, r2) = p.angles, best.angles
        row = {"yaw+yaw'": y1 + y2, "roll+roll'": r1 + r2, "pitch-pitch'": p1 - p2,
               "box": p.box[2]}
        if p.mesh is not None and best.mesh is not None:
            d = float(p.mesh[:, 0].mean() + best.mesh[:, 0].mean() - (w - 1))
            row["mesh x px"] = d
            row["mesh x %"] = 100.0 * d / p.box[2]
        if p.iris is not None and best.iris is not None:
            row["iris x px"] = float(p.iris[:, 0, 0].mean() + best.iris[:, 0, 0].mean()
                                     - (w - 1))
        e1, e2 = eye_yaw(p), eye_yaw(best)
        if e1 is not None and e2 is not None:
            row["eye yaw"] = e1 + e2
        rows.append(row)
    return rows


def gross(row: dict[str, Any]) -> bool:
    """A failed fit on one side (an angle asymmetry beyond :data:`GROSS_DEG`), not a bias."""
    return any(abs(row[k]) > GROSS_DEG for k in COLUMNS[:3])


def detection_pairs(det: Any, img: np.ndarray) -> list[tuple[float, float]]:
    """(mirror sum of the box centres' x less w - 1, the input pixel's size in image
    pixels) for each detection of the whole-image pass paired with its mirror's."""
    rgb = np.ascontiguousarray(img[:, :, ::-1])
    h, w = img.shape[:2]
    a, b = det.detect(rgb), det.detect(np.ascontiguousarray(rgb[:, ::-1]))
    out = []
    for d in a:
        cx = d.box[0] + d.box[2] / 2
        q = min(b, key=lambda e: abs(e.box[0] + e.box[2] / 2 - (w - 1 - cx)), default=None)
        if q is not None and abs(q.box[0] + q.box[2] / 2 - (w - 1 - cx)) <= 0.25 * d.box[2]:
            out.append((cx + q.box[0] + q.box[2] / 2 - (w - 1), max(w, h) / det.size))
    return out


def summary(rows: list[dict[str, Any]], key: str) -> str:
    v = np.array([r[key] for r in rows if key in r and not gross(r)])
    if v.size == 0:
        return "-"
    se = v.std(ddof=1) / math.sqrt(v.size) if v.size > 1 else math.nan
    return f"{v.mean():+.2f} ± {se:.2f} ({v.size})"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="mesh")
    parser.add_argument("--frames", type=int, default=8, help="frames per video (8)")
    parser.add_argument("--csv", type=Path, help="write one row per face pair here")
    args = parser.parse_args(argv)
    import cv2

    from withme.pose import create_estimator

    cv2.setNumThreads(1)
    kwargs: dict[str, Any] = {"max_faces": 32}
    if args.method == "mesh":
        kwargs["iris"] = True
    est: Any = create_estimator(args.method, **kwargs)
    groups: dict[str, list[dict[str, Any]]] = {}
    det_images: list[np.ndarray] = []
    for source, name, img in images(args.frames):
        det_images.append(img)
        for row in pairs(est, img):
            row["source"], row["image"] = source, name
            groups.setdefault(source, []).append(row)
    everything = [r for rows in groups.values() for r in rows]
    print(f"method {args.method}: mean ± standard error (pairs) of the mirror asymmetry")
    print(f"| source | pairs (gross > {GROSS_DEG:g} deg) | " + " | ".join(COLUMNS) + " |")
    print("|---|---:|" + "---:|" * len(COLUMNS))
    for name, rows in [*groups.items(), ("all", everything)]:
        cells = " | ".join(summary(rows, c) for c in COLUMNS)
        print(f"| {name} | {len(rows)} ({sum(map(gross, rows))}) | {cells} |")
    if args.method == "mesh":
        print("\ndetector boxes: mean ± standard error (pairs) of the box centres' x in I and "
              "I', less w - 1 (pixels), and the detector's input pixel in image pixels")
        print("| detector | pairs | box x px | input pixel px |")
        print("|---|---:|---:|---:|")
        for name, det in (("full range", est.detector), ("short range", est.near_detector)):
            d = [r for img in det_images for r in detection_pairs(det, img)]
            v = np.array([r[0] for r in d])
            px = np.mean([r[1] for r in d]) if d else math.nan
            print(f"| {name} | {len(d)} | {v.mean():+.2f} ± "
                  f"{v.std(ddof=1) / math.sqrt(max(len(d), 1)):.2f} | {px:.2f} |")
    if args.csv:
        with args.csv.open("w", newline="") as f:
            wr = csv.DictWriter(f, ["source", "image", "box", *COLUMNS], lineterminator="\n")
            wr.writeheader()
            for r in everything:
                wr.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v)
                             for k, v in r.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
