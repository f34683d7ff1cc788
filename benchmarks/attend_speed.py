"""Pose rows per second of ``withme attend`` beside the online core on the same rows.

Usage: python benchmarks/attend_speed.py [--frames 15000] [--repeat 3]

A generated ``pose.csv`` (withme's columns plus ``person``): four people in every frame at
30 fps, heads turning at random around the camera, in a five-target scene (two spheres, two
boxes, one turned, and a point). Timed, best of ``--repeat``:

* ``attend``, per attention model (``probabilistic``, the default; ``eyehead``; ``paper``):
  read the table, focus + W of every row, write ``focus.csv`` and ``withmeness.csv``
  (:func:`withme.cli.attend.attend_file`), as ``withme attend --attention MODEL`` does;
* ``core``: the online core with the default model (:meth:`withme.pipeline.online.OnlineCore.step`,
  frame by frame, person ids given) and :class:`~withme.pipeline.outputs.session.SessionWriter` on
  the same poses, already in memory (the baseline: what ``withme track`` spends after the
  estimator, and what ``attend`` computed before it was vectorised per person).

The target: attend processes at least 50,000 pose rows per second with each model. The
last line is ``rows=... attend_rows_per_s=... eyehead_rows_per_s=... paper_rows_per_s=...
core_rows_per_s=... speedup=...`` (``attend``: the default model; ``speedup``: attend over
the core).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

SCENE = {
    "name": "five",
    "camera": {"position": [0, 0, 0]},
    "targets": {
        "Robot": {"parent": "camera", "radius": 0.1},
        "Tablet": {"parent": "camera", "position": [0.3, 0.0, -0.4], "box": [0.2, 0.3, 0.02]},
        "Board": {"parent": "camera", "position": [0.2, 0.6, 0.1], "box": [0.05, 0.5, 0.4],
                  "rpy": [10, 20, 30]},
        "Door": {"parent": "camera", "position": [0.5, -0.7, 0.3]},
        "Window": {"parent": "camera", "position": [1.5, 0.0, 0.9], "radius": 0.4},
    },
}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=15000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args(argv)

    from scipy.spatial.transform import Rotation

    from withme.cli.attend import attend_file
    from withme.data.config import StudyConfig
    from withme.geometry.transforms import R_CAMERA_FROM_FRONTAL_FACE, aflw_angles_from_rotation
    from withme.io.posetable import read_pose_table
    from withme.io.scenefile import scene_from_dict
    from withme.pipeline.online import OnlineCore
    from withme.pipeline.outputs.session import SessionWriter
    from withme.pose.types import HeadPose

    scene = scene_from_dict(SCENE, "five")
    config = StudyConfig(name="five", targets=("Robot", "Tablet", "Board", "Door", "Window"),
                         phases={"p": ("Robot",), "q": ("Tablet", "Board")})
    rng = np.random.default_rng(0)
    n = args.frames * 4
    turns = Rotation.from_rotvec(rng.normal(0, 0.5, (n, 3)) * [0.5, 2.0, 0.5]).as_matrix()
    rot = turns @ R_CAMERA_FROM_FRONTAL_FACE
    angles = [aflw_angles_from_rotation(r) for r in rot[:4000]]  # cycled: the csv is text
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "pose.csv"
        lines = ["source,frame,t,face,yaw,pitch,roll,x,y,z,quality,person"]
        for k in range(n):
            f, p = divmod(k, 4)
            yaw, pitch, roll = angles[k % len(angles)]
            lines.append(f"bench,{f},{f / 30:.4f},{p},{yaw:.3f},{pitch:.3f},{roll:.3f},"
                         f"{-0.6 + 0.4 * p:.4f},0.0000,0.8000,0.900,{p}")
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        phases = Path(tmp) / "phases.csv"
        phases.write_text("start,end,phase\n0,100,p\n100,1000,q\n", encoding="utf-8")

        def run_attend(model: str) -> float:
            start = time.perf_counter()
            attend_file(path, scene, config, Path(tmp) / model, phases=phases,
                        attention=model)
            return time.perf_counter() - start

        table = read_pose_table(path)
        poses = [HeadPose(int(table.person[k]), table.rotation[k], table.translation[k],
                          (0, 0, 1, 1), np.zeros((68, 2)), 1.0) for k in range(n)]

        def run_core() -> float:
            from withme.data.phases import PhaseFeed

            core = OnlineCore(scene, config,
                              phases=PhaseFeed.from_intervals([(0, 100, "p"), (100, 1000, "q")]))
            start = time.perf_counter()
            intervals = [(0.0, 100.0, "p"), (100.0, 1000.0, "q")]
            with SessionWriter(Path(tmp) / "c", "bench", intervals, write_pose=False) as out:
                for f in range(args.frames):
                    rows = poses[4 * f : 4 * f + 4]
                    out.write(core.step(rows, f / 30, f, ids=[p.face_id for p in rows]))
            return time.perf_counter() - start

        models = ("probabilistic", "eyehead", "paper")
        best = {model: min(run_attend(model) for _ in range(args.repeat)) for model in models}
        core_s = min(run_core() for _ in range(max(1, args.repeat - 1)))
    print(f"{n} pose rows ({args.frames} frames x 4 people), 5 targets, best of {args.repeat}")
    for model in models:
        label = f"withme attend --attention {model}"
        print(f"  {label:42s} {n / best[model]:10.0f} rows/s ({best[model]:.2f} s)")
    print(f"  {'online core (probabilistic) + session writer':42s} {n / core_s:10.0f} rows/s "
          f"({core_s:.2f} s)")
    attend_s = best["probabilistic"]
    print(f"rows={n} attend_rows_per_s={n / attend_s:.0f} "
          f"eyehead_rows_per_s={n / best['eyehead']:.0f} "
          f"paper_rows_per_s={n / best['paper']:.0f} core_rows_per_s={n / core_s:.0f} "
          f"speedup={core_s / attend_s:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
