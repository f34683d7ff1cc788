"""Time per frame of head-pose estimation on a video, single-threaded, with decoding.

Usage: python benchmarks/pose_speed.py VIDEO [--methods mesh,paper] [--max-faces 4]
       [--no-four]

A method may be ``mesh:no-mirror``: ``mesh`` without the mirror image of each face's crop
(``--no-mesh-mirror``).

For each method, on the video as it is and on a "four-face" version of it (each frame a 2x2
mosaic of the frame, twice the size: four faces), prints the median, mean and 99th
percentile of the milliseconds per frame (decoding included), the median of each stage
(decode, detect, landmarks, PnP) and the share of frames with a pose, then each method's
mean against the first method's (the baseline of this run). The models are loaded and one
frame is run before timing starts. One thread: OpenCV, BLAS and the TFLite runtime.
"""

from __future__ import annotations

import os
import sys

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "TFLITE_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def run(video: str, method: str, max_faces: int, four: bool) -> tuple[np.ndarray, int]:
    """Per-frame (total, decode, detect, landmarks, pnp) ms and frames with a pose."""
    import cv2

    from withme.pose import create_estimator

    cap = cv2.VideoCapture(video)
    if not cap.isOpened():
        sys.exit(f"error: {video}: cannot open the video")
    fps = cap.get(cv2.CAP_PROP_FPS) or 30.0
    name, _, variant = method.partition(":")
    options = {"mirror": False} if variant == "no-mirror" else {}
    est = create_estimator(name, max_faces=max_faces, **options)
    ok, first = cap.read()
    if not ok:
        sys.exit(f"error: {video}: no frame decoded")
    est.estimate(np.tile(first, (2, 2, 1)) if four else first)  # warm up
    cap.release()
    est.reset()
    cap = cv2.VideoCapture(video)
    rows = []
    n = found = 0
    while True:
        t0 = time.perf_counter()
        ok, frame = cap.read()
        if ok and four:
            frame = np.tile(frame, (2, 2, 1))
        t1 = time.perf_counter()
        if not ok:
            break
        poses = est.estimate(frame, n / fps)
        t2 = time.perf_counter()
        st = est.times
        rows.append(((t2 - t0) * 1e3, (t1 - t0) * 1e3, st.detect, st.landmarks, st.pnp))
        found += bool(poses)
        n += 1
    cap.release()
    return np.array(rows), found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video")
    parser.add_argument("--methods", default="mesh,paper")
    parser.add_argument("--max-faces", type=int, default=4)
    parser.add_argument("--no-four", action="store_true", help="skip the four-face mosaic")
    args = parser.parse_args(argv)

    import cv2

    cv2.setNumThreads(1)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    cases = [False] if args.no_four else [False, True]
    print(f"{args.video}; ms per frame, decoding included, one thread")
    print(
        f"{'method':7} {'case':9} {'frames':>7} {'posed':>6} {'median':>7} {'mean':>7} "
        f"{'p99':>7} | {'decode':>6} {'detect':>6} {'landm.':>6} {'pnp':>6}  (medians)"
    )
    means: dict[tuple[str, bool], float] = {}
    for four in cases:
        for m in methods:
            a, found = run(args.video, m, args.max_faces, four)
            if not len(a):
                sys.exit(f"error: {args.video}: no frame decoded")
            tot = a[:, 0]
            means[(m, four)] = float(tot.mean())
            med = np.median(a, axis=0)
            print(
                f"{m:7} {'four-face' if four else 'clip':9} {len(a):7d} "
                f"{100 * found / len(a):5.1f}% {np.median(tot):7.2f} {tot.mean():7.2f} "
                f"{np.percentile(tot, 99):7.2f} | {med[1]:6.2f} {med[2]:6.2f} {med[3]:6.2f} "
                f"{med[4]:6.2f}"
            )
    base = methods[0]
    for four in cases:
        for m in methods[1:]:
            ratio = means[(m, four)] / means[(base, four)]
            print(f"mean {m} / {base} ({'four-face' if four else 'clip'}): {ratio:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
