"""Generated inputs whose answers are known by construction: a session, and videos.

Used by ``withme demo`` and the tests, so that everything runs on a fresh machine without
any recorded data.

* :func:`make_session`: an HRI 2016-style session (robot log + ELAN coding);
* :func:`demo_frames`: a short video of one real face photo, moved and tilted;
* :func:`two_person_video`: two real face photos rendered on 3D heads that turn to the
  robot, to each other and away at known times, with their true head poses.

The session (``hri2016`` preset, 0.1 s ticks):

* 10 s of lead-in and 10 s of lead-out with no phase and no coding, around ten 60 s
  blocks cycling through the phases of the study;
* the coding of each block: 48 s on expected targets, 9 s on a target that is not
  expected (facilitator or observer), 3 s on *other*;
* the robot sees what the coder saw, except, in each block, 6 s of ``lost_track``, 6 s
  where it finds no target (missing log lines: *other*) while the child looks at an
  expected target, and a 0.3 s drop-out that the gaze-shift filter removes.

Hence, per block and so for the session: coding W = 48 / 60 = 80 %; robot W =
36 / 54 = 66.7 % (lost track is excluded); robot W ignoring other = 36 / 45 = 80 %;
agreement = 48 / 54 = 88.9 % (the robot's 6 s of *other* disagree).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from withme.data.config import StudyConfig
from withme.geometry.camera import CameraIntrinsics
from withme.io.elan import write_elan
from withme.io.files import make_folder

TICK = 0.1
LEAD_IN = 100  # ticks
BLOCK = 600  # ticks
N_BLOCKS = 10
PHASES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Presentation", ("robot",)),
    ("Writing word", ("tablet", "robot")),
    ("Waiting for feedback", ("tablet", "selection")),
    ("Waiting for word to write", ("selection",)),
    ("Story telling", ("robot",)),
)


@dataclass(frozen=True)
class KnownAnswer:
    """The measures of the generated session, in percent (kappa as a fraction)."""

    withmeness_truth_pct: float = 100 * 48 / 60
    withmeness_robot_pct: float = 100 * 36 / 54
    withmeness_robot_no_other_pct: float = 100 * 36 / 45
    agreement_pct: float = 100 * 48 / 54


def _block_coding(expected: tuple[str, ...], k: int) -> list[str]:
    """Label per tick of one 60 s block, as coded."""
    labels: list[str] = []
    for i in range(480):  # 48 s on expected targets, switching halfway if two are expected
        labels.append(expected[0] if i < 240 or len(expected) == 1 else expected[1])
    labels += ["facilitator" if k % 2 == 0 else "observer"] * 90
    labels += ["other"] * 30
    return labels


def _block_robot(coding: list[str]) -> list[str | None]:
    """Label per tick as the robot logged it (``None`` = no line: no target found)."""
    robot: list[str | None] = list(coding)
    for i in range(100, 160):
        robot[i] = "lost_track"
    for i in range(300, 360):
        robot[i] = None
    for i in range(200, 203):  # a 0.3 s drop-out inside a fixation: a gaze shift
        robot[i] = None
    for i in range(570, 600):  # the coder's 'other': the robot finds no target either
        robot[i] = None
    return robot


def _runs(labels: list[str], offset: int) -> list[tuple[float, float, str]]:
    out: list[tuple[float, float, str]] = []
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            out.append(((offset + start) * TICK, (offset + i) * TICK, labels[start]))
            start = i
    return out


def make_session(folder: str | Path, name: str = "demo_session") -> tuple[Path, KnownAnswer]:
    """Write ``capturedFoA.csv`` and ``<name>.eaf`` into ``folder/name``; known answers."""
    root = make_folder(Path(folder) / name, "session folder")
    coding: list[str] = []
    phases: list[tuple[float, float, str]] = []
    for k in range(N_BLOCKS):
        phase, expected = PHASES[k % len(PHASES)]
        t0 = (LEAD_IN + k * BLOCK) * TICK
        phases.append((t0, t0 + BLOCK * TICK, phase))
        coding += _block_coding(expected, k)
    robot: list[str | None] = ["robot"] * LEAD_IN
    for k in range(N_BLOCKS):
        robot += _block_robot(coding[k * BLOCK : (k + 1) * BLOCK])
    robot += ["robot"] * LEAD_IN
    # The preset stamps robot lines at the end of their tick: line k holds on grid tick k+1.
    lines = [f"{i - 1}:{label}\n" for i, label in enumerate(robot) if label is not None and i > 0]
    (root / "capturedFoA.csv").write_text("".join(lines), encoding="utf-8")
    write_elan(
        root / f"{name}.eaf",
        {"Attention focus": _runs(coding, LEAD_IN), "Robot state": phases},
    )
    return root, KnownAnswer()


# -- a built-in video -----------------------------------------------------------------------
def astronaut_rgb() -> NDArray[np.uint8]:
    """The photo of Eileen Collins that scikit-image ships (``skimage.data.astronaut()``,
    512x512 RGB), the face of the built-in videos."""
    import importlib.util

    from withme.errors import BackendUnavailable

    if importlib.util.find_spec("skimage") is None:
        raise BackendUnavailable(
            "The built-in demo video is made from a photo that scikit-image ships, and "
            "scikit-image is not installed: pip install scikit-image (the 'demo' extra "
            "brings it on Python < 3.15; it had no wheel for Python 3.15 when this was "
            "written)"
        )
    from skimage import data

    rgb: NDArray[np.uint8] = data.astronaut()
    return rgb


def demo_frames(
    n: int = 60, fps: float = 10.0, size: tuple[int, int] = (640, 480)
) -> Iterator[tuple[int, float, NDArray[np.uint8]]]:
    """A short synthetic video from ``skimage.data.astronaut()`` (a real photograph that
    scikit-image ships): the face drifts across the frame and tilts, so that the head pose,
    and with it the focus, changes. ``(index, t, bgr_image)``, ``t = index / fps``.
    Needs OpenCV and scikit-image."""
    from withme.errors import require_module

    require_module("cv2", "pose")
    import cv2

    rgb = astronaut_rgb()  # 512x512, a face in the upper middle
    bgr = np.ascontiguousarray(rgb[:, :, ::-1])
    w, h = size
    for i in range(n):
        phase = 2 * math.pi * i / max(n, 1)
        angle = 12.0 * math.sin(phase)
        scale = 0.95 + 0.15 * math.sin(phase / 2)
        m = cv2.getRotationMatrix2D((256.0, 180.0), angle, scale)
        m[0, 2] += (w - 512) / 2 + 90 * math.sin(phase)
        m[1, 2] += (h - 512) / 2 + 40 + 25 * math.cos(phase)
        img = cv2.warpAffine(bgr, m, (w, h), borderMode=cv2.BORDER_REFLECT)
        yield i, i / fps, np.asarray(img, dtype=np.uint8)


# -- a two-person video with known head poses -------------------------------------------------
#: The scene of :func:`two_person_video`: the camera on the robot's head, looking along the
#: world's x axis; the robot is a sphere around the camera.
TWO_PERSON_SCENE = """\
name = "two-person"
[camera]
position = [0.0, 0.0, 0.0]
[targets.Robot]
parent = "camera"
radius = 0.08
[seats.left]
parent = "camera"
position = [0.45, 0.40, 0.0]
radius = 0.2
role = "Child"
[seats.right]
parent = "camera"
position = [0.45, -0.40, 0.0]
radius = 0.2
role = "Facilitator"
"""

#: Head half sizes (m) of the rendered ellipsoid: breadth, height, depth (adult head:
#: about 16 cm broad, 22 cm from chin to crown, 20 cm from brow to back).
HEAD_AXES = (0.08, 0.11, 0.10)
#: The sellion lies this far above the ellipsoid's centre (m).
SELLION_ABOVE = 0.02
#: The face photos are scaled so that landmarks 0 and 16 (the sides of the face at the ears)
#: are this far apart (m): 2 x 77.5 mm, as in the head model of the estimators.
FACE_WIDTH = 0.155


@dataclass(frozen=True)
class TwoPersonVideo:
    """A generated two-person video: ``frames()`` yields ``(index, t, bgr)``; ``truth[k]``
    the true poses of frame ``k`` as ``{person: (rotation, sellion)}`` (``T_camera_face``,
    metres; a person absent from a frame is absent from its dict); ``script[k]`` what each
    person looks at (``robot``, ``other``, ``away``, or ``None`` when absent); ``camera``
    the intrinsics (100 degrees horizontal field of view); ``scene_toml`` the scene."""

    n: int
    fps: float
    size: tuple[int, int]
    camera: CameraIntrinsics
    truth: list[dict[str, tuple[np.ndarray, np.ndarray]]]
    script: list[dict[str, str | None]]
    scene_toml: str
    textures: dict[str, tuple[np.ndarray, tuple[float, float], float, np.ndarray]]

    def frames(self) -> Iterator[tuple[int, float, NDArray[np.uint8]]]:
        for k in range(self.n):
            yield k, k / self.fps, render_frame(self, k)


def _texture(name: str) -> tuple[np.ndarray, tuple[float, float], float, np.ndarray]:
    """A face photo (BGR), the pixel of its sellion, its pixels per metre, and the
    rotation of the head in the photo (head frame: x right, y down, z away)."""
    import cv2

    if name == "astronaut":
        bgr = np.ascontiguousarray(astronaut_rgb()[:, :, ::-1])
        # measured once on the photo with withme's mesh estimator: sellion (landmark 27),
        # face width (landmarks 0-16) in pixels, and the photo's own head pose
        sellion, width_px, angles = (225.9, 101.0), 91.4, (-3.8, -22.9, 4.1)
    else:
        from withme.errors import require_module

        require_module("matplotlib", "demo")  # it ships the photo
        import matplotlib.cbook as cbook

        path = cbook.get_sample_data("grace_hopper.jpg", asfileobj=False)
        bgr = np.asarray(cv2.imread(str(path), cv2.IMREAD_COLOR), dtype=np.uint8)
        sellion, width_px, angles = (264.3, 185.2), 182.5, (0.5, -14.5, -3.3)
    from withme.geometry.transforms import rotation_from_aflw_angles

    offset = rotation_from_aflw_angles(*angles) @ _FRONTAL.T  # the photo's head rotation
    return np.ascontiguousarray(bgr), sellion, width_px / FACE_WIDTH, offset


def _look(at: np.ndarray, towards: np.ndarray) -> np.ndarray:
    """``T_camera_face`` rotation of a face at ``at`` looking at ``towards`` (optical frame),
    upright (its z axis toward the image's up)."""
    x = towards - at
    x = x / np.linalg.norm(x)
    y = np.cross(np.array([0.0, -1.0, 0.0]), x)
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _turn(r_from: np.ndarray, r_to: np.ndarray, s: float) -> np.ndarray:
    from scipy.spatial.transform import Rotation, Slerp

    rots = Rotation.from_matrix(np.stack([r_from, r_to]))
    return np.asarray(Slerp([0.0, 1.0], rots)([min(max(s, 0.0), 1.0)]).as_matrix()[0])


def two_person_video(fps: float = 15.0, size: tuple[int, int] = (640, 480)) -> TwoPersonVideo:
    """Two people side by side, 0.45 m in front of the camera and 0.8 m apart, for 16 s:

    ====== ======================= ==============================
    time s Child (left, astronaut) Facilitator (right, G. Hopper)
    ====== ======================= ==============================
    0-3    robot                   robot
    3-6    other                   other
    6-8    away                    robot
    8-10   robot                   (absent: left the view)
    10-13  other                   other
    13-16  robot                   away
    ====== ======================= ==============================

    "robot" = the camera; "other" = the other's head centre (48 degrees from the camera as
    seen from each head); "away" = 40 degrees outward, about the vertical (47 degrees from the
    robot). Turns take 0.3 s. The camera has a 100-degree horizontal field of view. Needs
    OpenCV, scikit-image and matplotlib.
    """
    w, h = size
    f = w / 2.0 / math.tan(math.radians(50.0))  # 100 degrees horizontal field of view
    camera = CameraIntrinsics(f, f, w / 2.0, h / 2.0, width=w, height=h)
    centre = {"Child": np.array([-0.40, 0.0, 0.45]), "Facilitator": np.array([0.40, 0.0, 0.45])}
    up = np.array([0.0, -SELLION_ABOVE, -HEAD_AXES[2]])  # sellion in the head frame
    blocks: list[tuple[float, dict[str, str | None]]] = [
        (0.0, {"Child": "robot", "Facilitator": "robot"}),
        (3.0, {"Child": "other", "Facilitator": "other"}),
        (6.0, {"Child": "away", "Facilitator": "robot"}),
        (8.0, {"Child": "robot", "Facilitator": None}),
        (10.0, {"Child": "other", "Facilitator": "other"}),
        (13.0, {"Child": "robot", "Facilitator": "away"}),
    ]
    n = round(16.0 * fps)

    def goal(person: str, what: str) -> np.ndarray:
        c = centre[person]
        other = centre["Facilitator" if person == "Child" else "Child"]
        if what == "robot":
            return _look(c, np.zeros(3))
        if what == "other":
            return _look(c, other)
        outward = 1.0 if person == "Child" else -1.0  # the sign that turns away from the other
        a = np.radians(40.0) * outward
        r = _look(c, np.zeros(3))
        turn = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0],
                         [-math.sin(a), 0.0, math.cos(a)]])
        return turn @ r

    truth: list[dict[str, tuple[np.ndarray, np.ndarray]]] = []
    script: list[dict[str, str | None]] = []
    current: dict[str, np.ndarray] = {p: goal(p, "robot") for p in centre}
    previous = dict(current)
    started = {p: 0.0 for p in centre}
    for k in range(n):
        t = k / fps
        block = [b for b in blocks if b[0] <= t + 1e-9][-1]
        poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        what_now: dict[str, str | None] = {}
        for person, what in block[1].items():
            what_now[person] = what
            if what is None:
                continue
            target = goal(person, what)
            if not np.allclose(target, current[person]):
                previous[person] = _current_rotation(previous[person], current[person],
                                                     t - started[person])
                current[person], started[person] = target, t
            r_cf = _current_rotation(previous[person], current[person], t - started[person])
            r_head = r_cf @ _FRONTAL.T
            poses[person] = (r_cf, centre[person] + r_head @ up)
        truth.append(poses)
        script.append(what_now)
    textures = {"Child": _texture("astronaut"), "Facilitator": _texture("hopper")}
    return TwoPersonVideo(n, fps, size, camera, truth, script, TWO_PERSON_SCENE, textures)


def _current_rotation(r_from: np.ndarray, r_to: np.ndarray, elapsed: float) -> np.ndarray:
    return _turn(r_from, r_to, elapsed / 0.3)


_FRONTAL = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])  # see geometry


def render_frame(video: TwoPersonVideo, k: int) -> NDArray[np.uint8]:
    """Frame ``k``: a grey wall and each present person's head, an ellipsoid textured with
    their photo, seen through the camera (perspective, nearest surface, no lighting)."""
    import cv2

    w, h = video.size
    img = np.full((h, w, 3), (96, 104, 112), dtype=np.uint8)
    cam = video.camera
    axes = np.asarray(HEAD_AXES)
    up = np.array([0.0, -SELLION_ABOVE, -HEAD_AXES[2]])
    for person, (r_cf, sellion) in video.truth[k].items():
        tex, (sx, sy), ppm, offset = video.textures[person]
        r_true = r_cf @ _FRONTAL.T
        centre = sellion - r_true @ up
        # the photo's face is turned by ``offset`` on the ellipsoid: undo it
        r_head = r_true @ offset.T
        # the pixels the head can cover: its bounding sphere, projected
        z = centre[2]
        rad = float(axes.max()) * 1.05
        u0, v0 = cam.fx * centre[0] / z + cam.cx, cam.fy * centre[1] / z + cam.cy
        half = cam.fx * rad / max(z - rad, 0.05)
        x0, x1 = max(int(u0 - half), 0), min(int(u0 + half) + 1, w)
        y0, y1 = max(int(v0 - half), 0), min(int(v0 + half) + 1, h)
        if x1 <= x0 or y1 <= y0:
            continue
        uu, vv = np.meshgrid(np.arange(x0, x1, dtype=np.float64), np.arange(y0, y1,
                                                                         dtype=np.float64))
        rays = np.stack([(uu - cam.cx) / cam.fx, (vv - cam.cy) / cam.fy, np.ones_like(uu)], -1)
        # ray o + s d in the head frame, scaled to the unit sphere: |(o + s d) / axes| = 1
        o = (r_head.T @ (-centre)) / axes
        d = (rays @ r_head) / axes
        a = np.sum(d * d, -1)
        b = 2.0 * (d @ o)
        c = float(o @ o) - 1.0
        disc = b * b - 4 * a * c
        hit = disc > 0
        s = (-b - np.sqrt(np.where(hit, disc, 0.0))) / (2 * a)
        q = (o + s[..., None] * d) * axes  # the surface point, head frame (m)
        front = hit & (q[..., 2] < 0)
        # texture: the photo seen from the front (orthographic), sellion at (sx, sy)
        mu = (sx + q[..., 0] * ppm).astype(np.float32)
        mv = (sy + (q[..., 1] + SELLION_ABOVE) * ppm).astype(np.float32)
        sampled = cv2.remap(tex, mu, mv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        region = img[y0:y1, x0:x1]
        region[front] = sampled[front]
        region[hit & ~front] = (40, 40, 50)  # the back of the head: hair
    return img


#: The study of the two-person video: the robot talks for 8 s, then the pair works together.
TWO_PERSON_PHASES: tuple[tuple[float, float, str], ...] = (
    (0.0, 8.0, "Robot talks"),
    (8.0, 16.0, "Pair work"),
)


def two_person_config() -> StudyConfig:
    """Targets Robot, Child and Facilitator; "Robot talks" expects the robot, "Pair work"
    the other person (either role); W over 30 s (the whole video)."""
    return StudyConfig(
        name="two-person",
        targets=("Robot", "Child", "Facilitator"),
        phases={"Robot talks": ("Robot",), "Pair work": ("Child", "Facilitator")},
        source="withme.synthetic.session.two_person_config",
    )


def truth_focus(
    video: TwoPersonVideo,
    scene: object,
    config: StudyConfig | None = None,
    phases: Sequence[tuple[float, float, str]] = (),
) -> dict[tuple[float, str], tuple[str, float]]:
    """What each person attends to on their true head poses: ``(t, name) -> (targets
    cell as in focus.csv, W)`` (``?`` while out of view), from the online core of this
    package (persons by role; ``config``: default the scene's)."""
    from withme.data.cells import format_targets
    from withme.data.phases import PhaseFeed
    from withme.geometry.scene import Scene
    from withme.pipeline.online import OnlineCore
    from withme.pose.types import HeadPose

    assert isinstance(scene, Scene)
    core = OnlineCore(scene, config, phases=PhaseFeed.from_intervals(list(phases)))
    ids = {"Child": 1, "Facilitator": 2}
    out: dict[tuple[float, str], tuple[str, float]] = {}
    for k in range(video.n):
        poses = [HeadPose(ids[p], r, sel, (0.0, 0.0, 1.0, 1.0), np.zeros((68, 2)), 1.0)
                 for p, (r, sel) in video.truth[k].items()]
        frame = core.step(poses, k / video.fps, k, ids=[p.face_id for p in poses])
        for person in frame.persons:
            out[(frame.t, person.name)] = (format_targets(person.targets), person.update.w)
    return out
