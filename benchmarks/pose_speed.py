"""Per-stage time of head-pose estimation on a video, single-threaded.

Usage: python benchmarks/pose_speed.py VIDEO [--method mesh] [--max-faces 4]

Prints the median and mean milliseconds per frame of each stage (decode, detect, landmarks,
PnP, total) and the share of frames with a pose, and ends with one line
``ms_per_frame=<median total> decode_ms_per_frame=<median decode>``. For ``mesh``, on
keyframes the detector and the landmark network run inside one MediaPipe graph, reported as
``detect``; on flow frames the optical flow is ``landmarks`` and the PnP ``pnp``. The first
frame includes loading the models.
"""

from __future__ import annotations

import os
import sys

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video")
    parser.add_argument("--method", default="mesh")
    parser.add_argument("--max-faces", type=int, default=4)
    args = parser.parse_args(argv)

    import cv2

    from withme.pose import create_estimator

    cv2.setNumThreads(1)
    cap = cv2.VideoCapture(args.video)
    if not cap.isOpened():
        sys.exit(f"error: {args.video}: cannot open the video")
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    est = create_estimator(args.method, max_faces=args.max_faces)
    rows = []
    n = found = 0
    while True:
        t0 = time.perf_counter()
        ok, frame = cap.read()
        t1 = time.perf_counter()
        if not ok:
            break
        poses = est.estimate(frame, n / fps)
        t2 = time.perf_counter()
        st = est.times
        rows.append(((t1 - t0) * 1e3, st.detect, st.landmarks, st.pnp, (t2 - t0) * 1e3))
        found += bool(poses)
        n += 1
    cap.release()
    if not rows:
        sys.exit(f"error: {args.video}: no frame decoded")
    a = np.array(rows)
    # the first frames include loading the models and starting the graph
    print(
        f"{args.video}: {n} frames, method {args.method}, pose on {found}/{n} frames "
        f"({100 * found / n:.1f}%)"
    )
    print(f"{'stage':10} {'median':>8} {'mean':>8}  ms/frame")
    for i, name in enumerate(("decode", "detect", "landmarks", "pnp", "total")):
        print(f"{name:10} {np.median(a[:, i]):8.2f} {a[:, i].mean():8.2f}")
    print(f"ms_per_frame={np.median(a[:, 4]):.2f} decode_ms_per_frame={np.median(a[:, 0]):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
