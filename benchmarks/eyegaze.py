"""Eye gaze: its cost per frame, and the check on the shared face videos.

    python benchmarks/eyegaze.py [--repeat N] [--sheet OUT.png]

1. Cost, on scikit-image's astronaut photograph (one face, 512x512), in the same run: the
   mesh backend without and with the iris network (``iris=True``: two 64x64 crops per
   face), and the eye model alone (:class:`withme.attention.eyes.EyeGazeModel` and the fusion in
   :class:`withme.attention.models.PersonAttention`) against the attention model without eyes.
2. Check (when ``../shared/data/videos`` is there): on chosen frames of the Pexels clip of
   a woman (``pyfeat_WolfgangLanger_Pexels.mp4``) and of the frontal
   ``pyfeat_single_face.mp4``, each frame estimated as a still: the head's pan, the
   eye-in-head yaw and its weight, the fused gaze's pan (person frame, degrees; + = the
   person's left). ``--sheet`` draws those frames with the head's axis (blue) and the fused
   gaze (green) from between the eyes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from withme.attention.models import AttentionSettings, PersonAttention
from withme.geometry.scene import SceneView, Sphere
from withme.pose import create_estimator

VIDEOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "videos"
#: frames to check: (video, frame, what is seen on it)
CHECK = (
    ("pyfeat_WolfgangLanger_Pexels.mp4", 48, "eyes shut"),
    ("pyfeat_WolfgangLanger_Pexels.mp4", 180, "eyes to her left, head a little to her right"),
    ("pyfeat_WolfgangLanger_Pexels.mp4", 188, "eyes to her left, head a little to her right"),
    ("pyfeat_WolfgangLanger_Pexels.mp4", 196, "eyes to her left, head a little to her right"),
    ("pyfeat_WolfgangLanger_Pexels.mp4", 220, "eyes to her left, head a little to her right"),
    ("pyfeat_WolfgangLanger_Pexels.mp4", 312, "eyes to her right, head a little to her left"),
    ("pyfeat_WolfgangLanger_Pexels.mp4", 364, "head to her left, irises centred"),
    ("pyfeat_single_face.mp4", 0, "frontal, looks near the camera"),
    ("pyfeat_single_face.mp4", 36, "frontal, looks near the camera"),
)


def view() -> SceneView:
    return SceneView(None, ("robot",), ("robot",), np.zeros((1, 3)), np.eye(3)[None],
                     (Sphere(0.1),))


def per_call_ms(fn: Any, repeat: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat * 1e3


def cost(repeat: int) -> None:
    import cv2
    from skimage import data

    image = np.ascontiguousarray(cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR))
    plain = create_estimator("mesh", max_faces=1)
    iris = create_estimator("mesh", max_faces=1, iris=True)
    rgb = np.ascontiguousarray(image[:, :, ::-1])
    pose = iris.estimate(image, None)[0]
    v = view()
    heads = PersonAttention(AttentionSettings("eyehead", head_share=1.0))
    eyes = PersonAttention(AttentionSettings("eyehead", head_share=1.0, eyes=True))
    t = [0.0]

    def step(model: PersonAttention) -> None:
        t[0] += 0.04
        model.update(t[0], pose, v)

    rows = [
        ("mesh, still (detector + mesh)", per_call_ms(lambda: plain.estimate(image, None),
                                                      repeat)),
        ("mesh + iris network, still", per_call_ms(lambda: iris.estimate(image, None),
                                                   repeat)),
        ("iris network alone (2 eyes)", per_call_ms(lambda: iris.iris_net.eyes(rgb, pose.mesh),
                                                    repeat * 5)),
        ("attention model, head only", per_call_ms(lambda: step(heads), repeat * 200)),
        ("attention model + eyes", per_call_ms(lambda: step(eyes), repeat * 200)),
    ]
    print("| step (one face) | ms per frame | ratio |")
    print("|---|---:|---:|")
    for k, (name, ms) in enumerate(rows):
        base = rows[0][1] if k < 3 else rows[3][1]
        print(f"| {name} | {ms:.3f} | {ms / base:.2f} |")
    print(f"iris network: {rows[2][1]:.2f} ms per face (on keyframes); eye model and "
          f"fusion added: {rows[4][1] - rows[3][1]:.3f} ms per face and frame")


def check(sheet: Path | None) -> None:
    import cv2

    if not VIDEOS.is_dir():
        print(f"check skipped: {VIDEOS} not found")
        return
    est = create_estimator("mesh", max_faces=1, iris=True)
    tiles = []
    print("| video | frame | seen | head pan | eye yaw | eye weight | gaze pan |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for name, frame, seen in CHECK:
        cap = cv2.VideoCapture(str(VIDEOS / name))
        cap.set(cv2.CAP_PROP_POS_FRAMES, frame)
        ok, image = cap.read()
        cap.release()
        if not ok:
            print(f"| {name} | {frame} | (not readable) | | | | |")
            continue
        est.reset()
        poses = est.estimate(image, None)
        if not poses:
            print(f"| {name} | {frame} | (no face) | | | | |")
            continue
        pose = poses[0]
        g = PersonAttention(AttentionSettings("eyehead", head_share=1.0, eyes=True)).update(
            0.0, pose, view()).gaze
        assert g is not None and g.eyes is not None
        pan = g.pan_tilt[0]
        print(f"| {name} | {frame} | {seen} | {g.head[0]:+.1f} | {g.eyes.yaw:+.1f} | "
              f"{g.eyes.weight:.2f} | {pan:+.1f} |")
        if sheet is not None:
            tiles.append(draw(image, pose, g, f"{frame}: head {g.head[0]:+.0f} gaze {pan:+.0f}"
                              f" w {g.eyes.weight:.1f}"))
    if sheet is not None and tiles:
        while len(tiles) % 3:
            tiles.append(np.zeros_like(tiles[0]))
        rows = [np.hstack(tiles[i:i + 3]) for i in range(0, len(tiles), 3)]
        cv2.imwrite(str(sheet), np.vstack(rows))
        print(f"sheet: {sheet}")


def draw(image: np.ndarray, pose: Any, gaze: Any, label: str) -> np.ndarray:
    import cv2

    img = image.copy()
    x, y, w, h = pose.box
    start = pose.mesh[168, :2]  # between the eyes
    for d, colour in ((pose.rotation[:, 0], (255, 0, 0)), (gaze.direction, (0, 255, 0))):
        end = start + 1.5 * w * d[:2]
        cv2.arrowedLine(img, (int(start[0]), int(start[1])), (int(end[0]), int(end[1])),
                        colour, 2, tipLength=0.1)
    for k in range(2):
        cx, cy = pose.iris[k, 0]
        cv2.circle(img, (int(cx), int(cy)), 2, (0, 0, 255), -1)
    cx, cy, half = int(x + w / 2), int(y + h / 2), int(0.9 * max(w, h))
    crop = img[max(cy - half, 0):cy + half, max(cx - half, 0):cx + half]
    crop = cv2.resize(crop, (320, 320))
    cv2.putText(crop, label, (5, 20), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 2)
    return crop


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=10)
    parser.add_argument("--sheet", type=Path, default=None)
    parser.add_argument("--no-check", action="store_true", help="the cost table only")
    args = parser.parse_args()
    cost(args.repeat)
    if not args.no_check:
        check(args.sheet)
    return 0


if __name__ == "__main__":
    sys.exit(main())
