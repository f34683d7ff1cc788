"""What the face-mesh crop should hold where it leaves the image: a check without labels.

Usage: python benchmarks/crop_border.py [--frames 8]

For each face that the mesh backend's detectors find in the shared photos and in
``--frames`` frames of each shared video, whose landmark crop (MediaPipe's, from the
detection) lies inside the image, the reference is the pose fitted to the mesh of that
crop. The image is then cut close around the face (its detection box grown by ``--margin``
of its size on each side, 0.15 and 0 by default), so that part of the same crop lies
outside, and the mesh is computed again in the same crop with the border black
(``BORDER_CONSTANT``) or replicated (``BORDER_REPLICATE``, MediaPipe's default). Prints the
mean and median absolute angle differences to the reference (degrees; the camera's
principal point moves with the cut). The AFLW images are not used (the evaluation set).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mirror_symmetry import images  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=8, help="frames per video (8)")
    parser.add_argument("--margin", type=float, nargs="+", default=[0.15, 0.0])
    args = parser.parse_args(argv)
    import cv2

    from withme.geometry.camera import CameraIntrinsics
    from withme.geometry.transforms import aflw_angles_from_rotation
    from withme.pose import create_estimator
    from withme.pose.facemesh import LANDMARK_SIZE, FaceDetector, Roi
    from withme.pose.mesh import fit_mesh

    cv2.setNumThreads(1)
    est = create_estimator("mesh", max_faces=32)
    net = est.landmarker.net  # type: ignore[attr-defined]
    borders = {"black": cv2.BORDER_CONSTANT, "replicated": cv2.BORDER_REPLICATE}

    def angles(rgb: np.ndarray, roi: Roi, border: int, cam: CameraIntrinsics) -> np.ndarray:
        crop = cv2.warpAffine(rgb, roi.corner_matrix(LANDMARK_SIZE),
                              (LANDMARK_SIZE, LANDMARK_SIZE), flags=cv2.INTER_LINEAR,
                              borderMode=border, borderValue=(0, 0, 0))
        outs = net(crop.astype(np.float32) / np.float32(255.0))
        pts = next(o for o in outs if o.size == 468 * 3).reshape(468, 3).astype(np.float64)
        mesh = np.column_stack([roi.to_image(pts, LANDMARK_SIZE),
                                pts[:, 2] * roi.size / LANDMARK_SIZE])
        return np.array(aflw_angles_from_rotation(fit_mesh(mesh, cam).fit.transform.rotation))

    diffs: dict[tuple[float, str], list[np.ndarray]] = {}
    for source, _, img in images(args.frames):
        if source == "synthetic":
            continue
        rgb = np.ascontiguousarray(img[:, :, ::-1])
        h, w = img.shape[:2]
        cam = CameraIntrinsics.from_focal(w, w, h)
        for det in est._detect(rgb, True):  # type: ignore[attr-defined]
            roi = FaceDetector.roi(det)
            reach = roi.size / 2 * math.sqrt(2)  # the turned square's corners
            if not (reach < roi.cx < w - 1 - reach and reach < roi.cy < h - 1 - reach):
                continue
            ref = angles(rgb, roi, cv2.BORDER_CONSTANT, cam)
            x, y, bw, bh = det.box
            for margin in args.margin:
                x0 = max(0, math.floor(x - margin * bw))
                y0 = max(0, math.floor(y - margin * bh))
                x1 = min(w, math.ceil(x + bw * (1 + margin)))
                y1 = min(h, math.ceil(y + bh * (1 + margin)))
                cut = np.ascontiguousarray(rgb[y0:y1, x0:x1])
                moved = Roi(roi.cx - x0, roi.cy - y0, roi.size, roi.angle)
                cam2 = CameraIntrinsics(cam.fx, cam.fy, cam.cx - x0, cam.cy - y0, np.zeros(5),
                                        x1 - x0, y1 - y0)
                for name, border in borders.items():
                    d = np.abs(angles(cut, moved, border, cam2) - ref)
                    diffs.setdefault((margin, name), []).append(d)
    print("| margin | border | faces | yaw | pitch | roll | mean | median |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for (margin, name), v in diffs.items():
        a = np.array(v)
        print(f"| {margin:g} | {name} | {len(a)} | {a[:, 0].mean():.2f} | {a[:, 1].mean():.2f} "
              f"| {a[:, 2].mean():.2f} | {a.mean():.2f} | {np.median(a.mean(axis=1)):.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
