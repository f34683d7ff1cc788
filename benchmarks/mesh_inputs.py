"""The cost of making the face-mesh network's two inputs (a face's crop and its mirror
image) with two warps, as before, or with one warp one pixel wider, as now.

Usage: python benchmarks/mesh_inputs.py [VIDEO] [--frames 120] [--repeats 7]

The crops are those ``mesh`` places on the first ``--frames`` frames of the four-face
version of VIDEO (each frame a 2x2 mosaic of itself; default: the shared
``pyfeat_WolfgangLanger_Pexels.mp4``). Prints the microseconds of CPU per meshed face
(``time.process_time``, one thread) to make both float inputs each way, best and median of
``--repeats`` passes, after checking that the two ways give the same pixels.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import numpy as np  # noqa: E402

VIDEO = (Path(__file__).resolve().parents[2] / "shared" / "data" / "videos"
         / "pyfeat_WolfgangLanger_Pexels.mp4")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", nargs="?", default=str(VIDEO))
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args(argv)
    import cv2

    from withme.pose import create_estimator
    from withme.pose.facemesh import LANDMARK_SIZE, FaceLandmarker, _crop_rgb, mirrored_matrix

    cv2.setNumThreads(1)
    cap = cv2.VideoCapture(args.video)
    est = create_estimator("mesh", max_faces=4)
    jobs = []
    for i in range(args.frames):
        ok, frame = cap.read()
        if not ok:
            break
        frame = np.tile(frame, (2, 2, 1))
        jobs += [(frame, FaceLandmarker.roi(p.mesh)) for p in est.estimate(frame, i / 30)
                 if p.mesh is not None]
    if not jobs:
        sys.exit(f"error: {args.video}: no face meshed")
    warp = {"flags": cv2.INTER_LINEAR, "borderMode": cv2.BORDER_REPLICATE}
    scale = np.float32(1 / 255.0)

    def two_warps(frame: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = _crop_rgb(frame, m, LANDMARK_SIZE, True, **warp)
        b = _crop_rgb(frame, mirrored_matrix(m, LANDMARK_SIZE), LANDMARK_SIZE, True, **warp)
        return a, b

    def one_warp(frame: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b = est.landmarker._crop(frame, m, True, True)
        return a, b

    for frame, roi in jobs:
        m = roi.corner_matrix(LANDMARK_SIZE)
        if not all(np.array_equal(x, y) for x, y in zip(two_warps(frame, m),
                                                          one_warp(frame, m), strict=True)):
            sys.exit("error: the two ways gave different pixels")
    times: dict[str, list[float]] = {"two warps": [], "one wider warp": []}
    for _ in range(args.repeats):
        for name, make in (("two warps", two_warps), ("one wider warp", one_warp)):
            t0 = time.process_time()
            for frame, roi in jobs:
                for crop in make(frame, roi.corner_matrix(LANDMARK_SIZE)):
                    crop.astype(np.float32) * scale
            times[name].append((time.process_time() - t0) / len(jobs) * 1e6)
    print(f"{len(jobs)} meshed faces of {args.video} (four-face frames); both inputs, "
          "us of CPU per face")
    for name, t in times.items():
        print(f"{name:15} best {min(t):6.0f}  median {np.median(t):6.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
