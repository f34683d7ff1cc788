"""Speed of the attention models: 4 people, 10 targets each, per frame.

Usage: python benchmarks/attention_speed.py

Generates 1000 frames of 4 heads turning smoothly among 10 sphere targets and runs every
model of :mod:`withme.attention.models` on them (one model object per person, as the online
core does). Prints the time per frame of each and what each adds to the paper's cone,
measured in the same run: the CPU time of this process (``time.process_time``, so that other
processes on a shared machine do not count), the best of 7 runs, the models' runs
alternating. A second table does the same through :meth:`withme.pipeline.online.OnlineCore.step`
(7 scene targets plus the 3 other heads = 10 targets per person; person bookkeeping and W
included).
"""

from __future__ import annotations

import math
import time

import numpy as np

from withme.attention.models import AttentionSettings, PersonAttention
from withme.geometry.scene import SceneView, Sphere
from withme.geometry.transforms import Transform

PEOPLE, TARGETS, FRAMES, RATE, REPEATS = 4, 10, 1000, 30.0, 7


def scene() -> tuple[list[list[Transform]], SceneView]:
    rng = np.random.default_rng(0)
    targets = rng.uniform([-1.5, -0.5, 1.0], [1.5, 0.5, 3.0], (TARGETS, 3))
    view = SceneView(None, tuple(f"T{k}" for k in range(TARGETS)),
                     tuple(f"T{k}" for k in range(TARGETS)), targets,
                     np.repeat(np.eye(3)[None], TARGETS, 0), tuple([Sphere(0.1)] * TARGETS))
    heads = rng.uniform([-1.0, -0.2, 1.5], [1.0, 0.2, 2.5], (PEOPLE, 3))
    poses: list[list[Transform]] = []
    for i in range(FRAMES):
        row = []
        for p in range(PEOPLE):
            k = (i // 40 + p) % TARGETS  # a new target every 40 frames
            d = targets[k] - heads[p] + 0.05 * np.sin([i / 7.0, i / 11.0, i / 13.0])
            x = d / np.linalg.norm(d)
            z = np.array([0.0, -1.0, 0.0]) - x[1] * x * -1.0
            z -= (z @ x) * x
            z /= np.linalg.norm(z)
            row.append(Transform(np.column_stack([x, np.cross(z, x), z]), heads[p]))
        poses.append(row)
    return poses, view


def run(settings: AttentionSettings, poses: list[list[Transform]], view: SceneView) -> float:
    models = [PersonAttention(settings) for _ in range(PEOPLE)]
    start = time.process_time()
    for i, row in enumerate(poses):
        t = i / RATE
        for m, pose in zip(models, row, strict=True):
            m.update(t, pose, view)
    return (time.process_time() - start) / len(poses)


def run_core(model: str, poses: list[list[Transform]], view: SceneView) -> float:
    import tempfile
    from pathlib import Path

    from withme.io.scenefile import read_scene
    from withme.pipeline.online import OnlineCore

    lines = ["[camera]"]
    for k in range(7):  # the first 7 targets, given in the camera's body frame
        x, y, z = view.positions[k]
        lines += [f"[targets.T{k}]", 'parent = "camera"',
                  f"position = [{z}, {-x}, {-y}]", "radius = 0.1"]
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.toml"
        path.write_text("\n".join(lines) + "\n", encoding="utf-8")
        core = OnlineCore(read_scene(path), appearance=None, attention=model)
    ids = list(range(1, PEOPLE + 1))
    start = time.process_time()
    for i, row in enumerate(poses):
        core.step(row, i / RATE, i, ids=ids)
    return (time.process_time() - start) / len(poses)


def main() -> None:
    poses, view = scene()
    # the runs of the models alternate, and each keeps its best: the machine's load (other
    # processes) then weighs on all alike
    rows = {name: math.inf for name in ("paper", "eyehead", "probabilistic")}
    for _ in range(REPEATS):
        for name in rows:
            rows[name] = min(rows[name], run(AttentionSettings(name), poses, view))
    base = rows["paper"]
    print(f"{PEOPLE} people x {TARGETS} targets, {FRAMES} frames; time per frame (all people)")
    print(f"{'model':<15} {'ms/frame':>9} {'added to paper, ms':>19} {'ratio':>6}")
    for name, sec in rows.items():
        print(f"{name:<15} {sec * 1e3:>9.3f} {(sec - base) * 1e3:>19.3f} {sec / base:>6.2f}")
    core = {name: math.inf for name in ("paper", "probabilistic")}
    for _ in range(REPEATS):
        for name in core:
            core[name] = min(core[name], run_core(name, poses, view))
    base = core["paper"]
    print(f"\nthrough OnlineCore.step ({PEOPLE} people, 7 scene targets + 3 heads each)")
    print(f"{'model':<15} {'ms/frame':>9} {'added to paper, ms':>19} {'ratio':>6}")
    for name, sec in core.items():
        print(f"{name:<15} {sec * 1e3:>9.3f} {(sec - base) * 1e3:>19.3f} {sec / base:>6.2f}")


if __name__ == "__main__":
    main()
