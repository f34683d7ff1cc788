"""Head-pose accuracy on an AFLW2000-3D-format folder (``images/*.jpg``, ``labels/*.mat``).

Usage: python benchmarks/headpose_aflw.py DIR [--methods paper,mesh] [--subset all]
[--csv OUT]

Protocol: intrinsics of focal length 500 px, principal point at the image centre, no
distortion; images with any ``Pose_Para`` angle beyond 99 degrees are dropped; one face per
image (the detection nearest the image centre). Prints, for each method, the detection rate
and the mean absolute error of yaw, pitch, roll and their mean, over the images that the
``paper`` method detects, over all that each method detects, and over those of the
held-out half (:func:`held_out`: a split fixed by the images' names, made before any score
was looked at, which no choice of a parameter may look at). ``--subset choice`` runs
and reports only the other half, the one choices are made on; ``--subset held-out`` only
the held-out half. The last column is each method's mean wall time per image (detection,
landmarks and fit, ms; it depends on the machine's load).
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import math
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

FOCAL_PX = 500.0
LIMIT_DEG = 99.0


def held_out(name: str) -> bool:
    """Whether an image is in the held-out half: the first byte of the SHA-256 of its file
    name is odd (a split by name only, independent of the labels and of any result)."""
    return hashlib.sha256(name.encode()).digest()[0] % 2 == 1


def load_labels(label: Path) -> tuple[float, float, float]:
    """(yaw, pitch, roll) degrees from an AFLW2000-3D ``.mat`` (``Pose_Para``)."""
    import scipy.io

    pose = scipy.io.loadmat(str(label))["Pose_Para"].reshape(-1)
    pitch, yaw, roll = (math.degrees(float(v)) for v in pose[:3])
    return yaw, pitch, roll


SUBSETS = ("all", "choice", "held-out")


def in_subset(name: str, subset: str) -> bool:
    """Whether an image is run under ``--subset`` (``all``, ``choice`` or ``held-out``)."""
    return subset == "all" or held_out(name) == (subset == "held-out")


def evaluate(
    folder: Path, methods: list[str], subset: str = "all"
) -> tuple[dict[str, dict[str, tuple[float, float, float]]], dict[str, float]]:
    """Each method's angles by image name (plus ``"_truth"``) and its mean wall time per
    image (ms)."""
    import cv2

    from withme.geometry.camera import CameraIntrinsics
    from withme.pose import create_estimator

    cv2.setNumThreads(1)
    images = sorted((folder / "images").glob("*.jpg"))
    if not images:
        sys.exit(f"error: no images/*.jpg in {folder}")
    estimators = {m: create_estimator(m) for m in methods}
    results: dict[str, dict[str, tuple[float, float, float]]] = {m: {} for m in methods}
    spent = dict.fromkeys(methods, 0.0)
    results["_truth"] = {}
    for img_path in images:
        label = folder / "labels" / (img_path.stem + ".mat")
        truth = load_labels(label)
        if max(abs(a) for a in truth) > LIMIT_DEG or not in_subset(img_path.name, subset):
            continue
        results["_truth"][img_path.name] = truth
        img = cv2.imread(str(img_path))
        if img is None:
            sys.exit(f"error: {img_path}: not a readable image")
        h, w = img.shape[:2]
        camera = CameraIntrinsics.from_focal(FOCAL_PX, w, h)
        for m, est in estimators.items():
            est.camera = camera
            t0 = time.perf_counter()
            poses = est.estimate(img)
            spent[m] += time.perf_counter() - t0
            if not poses:
                continue
            centre = np.array([w / 2, h / 2])
            best = min(
                poses,
                key=lambda p: float(
                    np.linalg.norm(np.array(p.box[:2]) + np.array(p.box[2:]) / 2 - centre)
                ),
            )
            results[m][img_path.name] = best.angles
    n = max(len(results["_truth"]), 1)
    return results, {m: 1e3 * spent[m] / n for m in methods}


def mae(
    est: dict[str, tuple[float, float, float]],
    truth: dict[str, tuple[float, float, float]],
    names: set[str],
) -> tuple[float, float, float, float]:
    if not names:
        return (math.nan,) * 4
    err = np.array([np.abs(np.subtract(est[n], truth[n])) for n in sorted(names)])
    yaw, pitch, roll = err.mean(axis=0)
    return float(pitch), float(yaw), float(roll), float(err.mean())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--methods", default="paper,mesh")
    parser.add_argument(
        "--subset", choices=SUBSETS, default="all",
        help="the images run: all, the half choices are made on, or the held-out half",
    )
    parser.add_argument("--csv", type=Path, help="write per-image angles here")
    args = parser.parse_args(argv)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    if "paper" not in methods:
        methods.insert(0, "paper")
    res, ms = evaluate(args.folder, methods, args.subset)
    truth = res.pop("_truth")
    n = len(truth)
    paper_names = set(res["paper"])
    held = {name for name in truth if held_out(name)}
    print(f"{n} images within {LIMIT_DEG:g} degrees, subset {args.subset} "
          f"({len(held)} held out); focal {FOCAL_PX:g} px")
    print(f"{'method':8} {'subset':14} {'n':>3} {'pitch':>6} {'yaw':>6} {'roll':>6} {'mean':>6} "
          f"{'ms/img':>6}")
    for m in methods:
        names = set(res[m])
        print(f"{m:8} detected {len(names)}/{n} = {100 * len(names) / n:.1f}% "
              f"(held out: {len(names & held)}/{len(held)})")
        rows = [("paper-detected", names & paper_names), ("all-detected", names)]
        if args.subset == "all":
            rows.append(("held-out", names & held))
        for subset, sel in rows:
            p, y, r, mean = mae(res[m], truth, sel)
            print(f"{m:8} {subset:14} {len(sel):3d} {p:6.2f} {y:6.2f} {r:6.2f} {mean:6.2f} "
                  f"{ms[m]:6.1f}")
    if args.csv:
        with args.csv.open("w", newline="") as f:
            wr = csv.writer(f)
            wr.writerow(
                ["image", "method", "yaw", "pitch", "roll", "true_yaw", "true_pitch", "true_roll"]
            )
            for m in methods:
                for name, a in sorted(res[m].items()):
                    wr.writerow(
                        [name, m, *(f"{v:.3f}" for v in a), *(f"{v:.3f}" for v in truth[name])]
                    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
