"""CPU time of one face descriptor: withme's numpy run of dlib's ResNet against dlib's own.

Usage: python benchmarks/descriptor_speed.py [--repeat 30]

The face chip is scikit-image's astronaut (a real photo) as withme's estimator and
:meth:`withme.people.appearance.FaceDescriptor.sample` cut it. Each runtime describes it
``--repeat`` times, the two interleaved in rounds of 5; one thread (BLAS and OpenCV), as a
batch worker runs. Prints the median CPU ms per descriptor of each, the ratio dlib / numpy
(dlib's runtime is the baseline of the run) and the largest difference between the two
descriptors. The last line is ``numpy_ms=... dlib_ms=... speedup=... max_abs_diff=...``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=30, help="descriptors per runtime")
    args = parser.parse_args(argv)

    import cv2
    from skimage import data

    from withme.people.appearance import FaceDescriptor
    from withme.pose import create_estimator

    cv2.setNumThreads(1)
    bgr = np.ascontiguousarray(data.astronaut()[:, :, ::-1])
    poses = create_estimator("mesh").estimate(bgr)
    if not poses:
        raise SystemExit("error: no face found in the astronaut photo")
    models = {"numpy": FaceDescriptor(), "dlib": FaceDescriptor(runtime="dlib")}
    chip = models["numpy"].sample(bgr, poses[0])
    assert chip is not None
    out = {name: m.describe(chip) for name, m in models.items()}  # loaded and warmed up
    times: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(max(1, args.repeat // 5)):
        for name, model in models.items():
            for _ in range(5):
                start = time.process_time()
                model.describe(chip)
                times[name].append(1e3 * (time.process_time() - start))
    med = {name: statistics.median(v) for name, v in times.items()}
    diff = float(np.abs(out["numpy"] - out["dlib"]).max())
    print(f"one face descriptor (150x150 chip of skimage's astronaut), one thread, "
          f"{len(times['numpy'])} each, CPU ms")
    print(f"{'runtime':8} {'median':>8} {'min':>8} {'max':>8}")
    for name, v in times.items():
        print(f"{name:8} {med[name]:8.2f} {min(v):8.2f} {max(v):8.2f}")
    print(f"dlib / numpy: {med['dlib'] / med['numpy']:.1f}; largest difference between the "
          f"two descriptors: {diff:.1e}")
    print(f"numpy_ms={med['numpy']:.2f} dlib_ms={med['dlib']:.2f} "
          f"speedup={med['dlib'] / med['numpy']:.2f} max_abs_diff={diff:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
