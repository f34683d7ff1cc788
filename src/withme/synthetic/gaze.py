"""Generated people looking at targets, with known focus: for choosing and checking the
attention models on people nobody coded.

:func:`generate_recording` draws a scene like a robot's head camera facing seated people
(the robot's head a sphere around the camera, the people side by side in front of it,
optionally an object on the table between them) and, for each person, an eye-head
behaviour drawn from the ranges the literature reports, then plays a focus process:

* **Focus**: episodes of log-normal duration (median ``episode`` s), each on a target drawn
  from the person's own preferences (a Dirichlet draw of concentration ``preference``:
  some people look mostly at one target), or *no target* (``unfocused`` of the episodes): then
  the gaze rests on a direction between and around the targets, at least
  ``unfocused_clearance`` degrees off every target's sphere. With ``opening`` (s), every
  person first looks at the robot for that long (the robot opens the session); with
  ``talk``, the other people get that share of the looks at a target (a conversation), the
  fixed targets the rest, each side in the person's own proportions.
* **Eye-head coordination** (pan and tilt apart, degrees in the person frame of
  :mod:`withme.attention.eyehead`): ``head = reference + share * (gaze - reference) + bias``, the
  share drawn in ``share_pan`` / ``share_tilt`` (Freedman & Sparks 1997: the head's share
  of a shift grows from near 0 to near 1 with its amplitude; Stiefelhagen & Zhu 2002: 0.69
  on average in meetings), the reference near the middle of the targets, a tilt ``bias``
  (a head pitched down or up, degrees, standard deviation ``tilt_bias``). With ``settle``
  (a range, ``(0, 0)`` by default) the reference is not fixed: a person settles toward
  where they attend, their reference moving by ``m`` (drawn in ``settle``) of the way from
  its start to the mean gaze of the last 30 s (the eye-head model's own assumption with
  ``m = 1``; a person who keeps their posture, ``m = 0``).
* **Head motion and measurement**: the head moves toward its goal with a first-order lag
  (0.1 s), and the measured head direction adds white noise (``noise`` degrees, drawn per
  person) and a slow drift (an Ornstein-Uhlenbeck process, 2 degrees, 5 s).
* **Tracker re-detections** (``redetect`` per minute and person, 0 by default): a monocular
  tracker reads a face's distance from its size, and reads it anew, with a new error, each
  time it re-detects the face. Each person's measured position is their true one scaled
  along the camera's ray by ``1 + e``, ``e`` drawn (standard deviation ``depth_error``) at the
  start and again at each re-detection (a Poisson process): another person's tracked
  direction then jumps while the observer's head, which looks at the true person, stays
  put. The head rotations are measured as before (a tracker reads them from the face's
  appearance, not its distance); the generated focus follows the true positions.

The answer is the focus that generated each frame. Only numpy: no file or image library.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from withme.attention.eyehead import OPTICAL_UP, direction, pan_tilt, person_frame
from withme.pipeline.online import HEAD_RADIUS

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.data.poses import PoseTable
    from withme.geometry.scene import Scene

FloatArray = NDArray[np.float64]

#: Name of the robot's head (a sphere around the camera) in generated recordings.
ROBOT = "Robot"
#: Name of the object on the table, when there is one.
OBJECT = "Tablet"


@dataclass(frozen=True)
class PopulationRanges:
    """The ranges people and scenes are drawn from (degrees, seconds, metres); ``opening``
    (s) and ``talk`` (a share, ``None``: the drawn preferences alone): see the module."""

    share_pan: tuple[float, float] = (0.3, 0.95)
    share_tilt: tuple[float, float] = (0.5, 1.0)
    tilt_bias: float = 6.0
    preference: float = 1.0
    reference_scatter: float = 10.0
    noise: tuple[float, float] = (2.0, 6.0)
    episode: float = 1.5
    unfocused: float = 0.2
    unfocused_clearance: float = 12.0
    seat_x: tuple[float, float] = (0.2, 0.6)
    seat_z: tuple[float, float] = (0.8, 1.6)
    with_object: float = 0.5
    opening: float = 0.0
    talk: float | None = None
    redetect: float = 0.0
    depth_error: float = 0.0
    settle: tuple[float, float] = (0.0, 0.0)


#: A session like ``vfoa_idiap``'s (the variation ``benchmarks/adaptive_choice.py
#: --conversation`` scores): the robot opens with 10 s on itself, then the people talk with
#: each other (0.8 of the looks at a target, episodes of 3 s), and their pan share is near
#: the fixed model's 0.69 (0.6 to 0.8). The mean head direction, the eye-head model's
#: reference, swings from the robot to the other person, so a target offset learnt during
#: the opening is stale after it.
CONVERSATION = PopulationRanges(opening=10.0, talk=0.8, episode=3.0, share_pan=(0.6, 0.8))

#: :data:`CONVERSATION` with tracker re-detections (the variation ``benchmarks/adaptive_choice.py
#: --redetected`` scores): 1.5 per minute and person, each a new depth error of standard
#: deviation 8 %. Read off the pose inputs of ``vfoa_idiap`` (not its coding): each person's
#: tracked distance holds for tens of seconds and then steps, person 1's from 1.11 to 1.23 m
#: at 27 s (+11 %), person 2's from 1.30 to 1.14 m at 24-27 s (-12 %; a fresh error of
#: standard deviation ``s`` steps by ``s * sqrt(2)`` on average), one or two steps per person
#: in 49 s; together they turn person 2's direction from person 1 by 19 degrees (-94 to -75)
#: while person 1's head, on them before and after, moves by 4 (-72 to -76).
REDETECTED = replace(CONVERSATION, redetect=1.5, depth_error=0.08)

#: :data:`REDETECTED` whose people settle toward where they attend (``settle`` 0 to 1; the
#: variation ``benchmarks/adaptive_choice.py --settling`` scores). Read off the pose inputs
#: of ``vfoa_idiap``: person 1's head toward the robot's side points at -10 degrees pan in
#: the first 10 s and at -29 to -35 after 20 s on the other person, while their head toward
#: the other person moves by 4: the head's resting direction itself moved, which a fixed
#: reference (``settle`` 0) does not make.
SETTLING = replace(REDETECTED, settle=(0.0, 1.0))


@dataclass
class GeneratedPerson:
    """One generated person: ``share`` (pan, tilt), ``bias`` (tilt, degrees), ``noise``
    (degrees), and per frame the head pose ``rotations`` (n, 3, 3) and ``positions`` (n, 3)
    (``T_optical_face`` as the tracker measures it, m), the true ``focus`` (a target name,
    ``None`` = no target) and the tracker's relative ``depth_error`` (n,) (the measured
    position is the true one times ``1 + depth_error``; zeros without re-detections)."""

    name: str
    share: tuple[float, float]
    bias: float
    noise: float
    rotations: FloatArray
    positions: FloatArray
    focus: list[str | None] = field(default_factory=list)
    depth_error: FloatArray = field(default_factory=lambda: np.zeros(0))


@dataclass
class GeneratedRecording:
    """A generated recording: ``times`` (n,) s; fixed targets by name: position (m, optical
    frame) and sphere radius (m); the people (each the others' target, a head of
    :data:`HEAD_RADIUS`)."""

    times: FloatArray
    targets: dict[str, tuple[FloatArray, float]]
    people: list[GeneratedPerson]


def _face_rotation(forward: FloatArray, up: FloatArray) -> FloatArray:
    """``R_optical_face`` of a face looking along ``forward`` (REP-155: x forward, z up)."""
    x = forward / np.linalg.norm(forward)
    y = np.cross(up, x)
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def generate_recording(
    seed: int,
    duration: float = 60.0,
    rate: float = 22.0,
    n_people: int = 2,
    ranges: PopulationRanges | None = None,
) -> GeneratedRecording:
    """A recording of ``n_people`` people (see the module), ``duration`` s at ``rate`` Hz,
    reproducible from ``seed``."""
    r = ranges or PopulationRanges()
    rng = np.random.default_rng(seed)
    n = round(duration * rate)
    times = np.arange(n) / rate
    up = np.asarray(OPTICAL_UP, dtype=np.float64)
    targets: dict[str, tuple[FloatArray, float]] = {ROBOT: (np.zeros(3), 0.12)}
    if rng.random() < r.with_object:
        targets[OBJECT] = (np.array([rng.uniform(-0.15, 0.15), 0.3, rng.uniform(0.5, 0.7)]),
                           0.10)
    # seats from left to right, spread over both sides of the camera
    xs = np.sort(rng.uniform(*r.seat_x, size=n_people) * rng.choice([-1, 1], n_people))
    if n_people > 1 and len(set(np.sign(xs).tolist())) == 1:  # people on both sides
        xs[0] = -xs[0]
        xs.sort()
    seats = [np.array([x, rng.uniform(-0.05, 0.05), rng.uniform(*r.seat_z)]) for x in xs]
    names = [f"person_{i + 1}" for i in range(n_people)]
    sway = [np.cumsum(rng.normal(0, 0.002, (n, 3)), axis=0) for _ in seats]
    positions = [seat + np.clip(s, -0.03, 0.03) for seat, s in zip(seats, sway, strict=True)]
    people = []
    for i, name in enumerate(names):
        share = (rng.uniform(*r.share_pan), rng.uniform(*r.share_tilt))
        bias = float(rng.normal(0, r.tilt_bias))
        noise = float(rng.uniform(*r.noise))
        # a stream of its own, so that a population without settling draws as before
        settle = (float(np.random.default_rng([seed, 2, i]).uniform(*r.settle))
                  if r.settle[1] > 0 else 0.0)
        people.append(_play(rng, times, name, i, names, positions, targets, share, bias,
                            noise, r, up, settle))
    for i, person in enumerate(people):
        # a stream of its own, so that the people are those of the same seed without it
        person.depth_error = _depth_error(np.random.default_rng([seed, 1, i]), times, r)
        person.positions = person.positions * (1.0 + person.depth_error)[:, None]
    return GeneratedRecording(times, targets, people)


def _depth_error(rng: np.random.Generator, times: FloatArray, r: PopulationRanges
                 ) -> FloatArray:
    """The tracker's relative depth error per frame (see the module): ``N(0, depth_error)``
    drawn at the start and at each re-detection (``redetect`` per minute); zeros without."""
    n = times.size
    if r.redetect <= 0 or r.depth_error <= 0 or n == 0:
        return np.zeros(n)
    out = np.empty(n)
    t, k = float(times[0]), 0
    while k < n:
        t += rng.exponential(60.0 / r.redetect)
        end = int(np.searchsorted(times, t))
        out[k:end] = rng.normal(0.0, r.depth_error)
        k = end
    return out


def _play(rng: np.random.Generator, times: FloatArray, name: str, i: int, names: list[str],
          positions: list[FloatArray], targets: dict[str, tuple[FloatArray, float]],
          share: tuple[float, float], bias: float, noise: float, r: PopulationRanges,
          up: FloatArray, settle: float = 0.0) -> GeneratedPerson:
    n = times.size
    dt = float(times[1] - times[0]) if n > 1 else 0.05
    own = positions[i]
    choices = [*targets, *(m for m in names if m != name)]
    prefs = rng.dirichlet(np.full(len(choices), r.preference))

    def where(k: int, what: str) -> tuple[FloatArray, float]:
        if what in targets:
            return targets[what]
        return positions[names.index(what)][k], HEAD_RADIUS

    frame0 = person_frame(own[0], up)
    dirs0 = np.array([pan_tilt(where(0, c)[0] - own[0], frame0) for c in choices])
    reference = dirs0.mean(axis=0) + np.array([rng.normal(0, r.reference_scatter), 0.0])
    lo, hi = dirs0[:, 0].min() - 25.0, dirs0[:, 0].max() + 25.0
    if r.talk is not None:  # a conversation: the people get ``talk`` of the looks
        people = np.array([c not in targets for c in choices])
        if people.any() and not people.all():
            prefs = np.where(people, r.talk * prefs / prefs[people].sum(),
                             (1.0 - r.talk) * prefs / prefs[~people].sum())
    focus: list[str | None] = []
    goal = np.zeros((n, 2))
    k = 0
    opening = min(n, round(r.opening / dt))
    while k < n:
        span = max(1, round(max(0.3, rng.lognormal(math.log(r.episode), 0.6)) / dt))
        what: str | None
        if k < opening:  # everyone looks at the robot while it opens the session
            what, g, span = ROBOT, None, opening
        elif rng.random() < r.unfocused:
            what, g = None, _free_direction(rng, k, own, choices, where, lo, hi, r, up)
        else:
            what = str(rng.choice(choices, p=prefs))
            g = None
        for j in range(k, min(n, k + span)):
            if what is not None:  # follows a moving target
                g = pan_tilt(where(j, what)[0] - own[j], person_frame(own[j], up))
            assert g is not None
            goal[j] = g
            focus.append(what)
        k += span
    s = np.array(share)
    rest = np.broadcast_to(reference, goal.shape)
    if settle > 0:  # the reference moves toward the mean gaze of the last 30 s
        window = max(1, round(30.0 / dt))
        c = np.cumsum(np.vstack([np.zeros((1, 2)), goal]), axis=0)
        lo_k = np.maximum(np.arange(n) + 1 - window, 0)
        mean = (c[1:] - c[lo_k]) / (np.arange(n) + 1 - lo_k)[:, None]
        rest = reference + settle * (mean - reference)
    head_goal = rest + s * (goal - rest) + np.array([0.0, bias])
    head = np.empty_like(head_goal)
    head[0] = head_goal[0]
    lag = 1.0 - math.exp(-dt / 0.1)
    for j in range(1, n):
        head[j] = head[j - 1] + lag * (head_goal[j] - head[j - 1])
    drift = np.zeros((n, 2))
    a = math.exp(-dt / 5.0)
    for j in range(1, n):
        drift[j] = a * drift[j - 1] + math.sqrt(1 - a * a) * rng.normal(0, 2.0, 2)
    measured = head + drift + rng.normal(0, noise, (n, 2))
    rotations = np.array([_face_rotation(direction(measured[j], person_frame(own[j], up)), up)
                          for j in range(n)])
    return GeneratedPerson(name, (float(s[0]), float(s[1])), bias, noise, rotations,
                           own.copy(), focus, np.zeros(n))


def _free_direction(rng: np.random.Generator, k: int, own: FloatArray, choices: list[str],
                    where: object, lo: float, hi: float, r: PopulationRanges,
                    up: FloatArray) -> FloatArray:
    """A gaze direction (pan, tilt) at least ``unfocused_clearance`` off every target."""
    frame = person_frame(own[k], up)
    spots = []
    for c in choices:
        pos, radius = where(k, c)  # type: ignore[operator]
        v = pos - own[k]
        spots.append((pan_tilt(v, frame),
                      math.degrees(math.asin(min(1.0, radius / np.linalg.norm(v))))))
    for _ in range(200):
        g = np.array([rng.uniform(lo, hi), rng.normal(-5.0, 10.0)])
        gv = direction(g, frame)
        if all(math.degrees(math.acos(min(1.0, max(-1.0, float(gv @ direction(c, frame))))))
               - rad > r.unfocused_clearance for c, rad in spots):
            return g
    return np.array([hi + 20.0, 0.0])


def run_attention(recording: GeneratedRecording, settings: object) -> dict[str, NDArray[np.int64]]:
    """Each person's focus code per frame (of :func:`recording_config`) under an attention
    model (:class:`withme.attention.models.AttentionSettings`), through the same samples as
    ``withme scene fit`` (:func:`withme.fitting.fit.person_samples`: the other people are
    targets, as in the online core)."""
    from withme.fitting.fit import focus_codes, person_samples

    samples = person_samples(recording_table(recording), recording_scene(recording),
                             recording_config())
    return {p.name: focus_codes(samples[p.name], None, settings)  # type: ignore[arg-type]
            for p in recording.people}


def agreement(recording: GeneratedRecording, focus: dict[str, NDArray[np.int64]]
              ) -> dict[str, float]:
    """Per person, the share of frames whose focus is the generated one."""
    return {p.name: float(np.mean(focus[p.name] == truth_codes(recording, p)))
            for p in recording.people}


def recording_scene(recording: GeneratedRecording) -> Scene:
    """The recording's fixed targets as a :class:`withme.geometry.scene.Scene` (the camera at the
    root's origin, looking along its x axis; every target a sphere)."""
    from withme.geometry.scene import CAMERA, Frame, Scene, Sphere
    from withme.geometry.transforms import R_OPTICAL_FROM_BODY, Transform

    body_from_optical = R_OPTICAL_FROM_BODY.T
    frames = [Frame(CAMERA, "world", Transform(np.eye(3), np.zeros(3)), is_target=False)]
    for name, (pos, radius) in recording.targets.items():
        frames.append(Frame(name, "world", Transform(np.eye(3), body_from_optical @ pos),
                            shape=Sphere(radius)))
    return Scene(frames, name="generated", source="withme.synthetic.gaze")


def recording_table(recording: GeneratedRecording) -> PoseTable:
    """The people's head poses as a :class:`withme.data.poses.PoseTable` (person ids 1, 2,
    ... in the order of ``recording.people``, named ``person_<id>`` as the core names them)."""
    from withme.data.poses import PoseTable

    n, m = recording.times.size, len(recording.people)
    frame = np.repeat(np.arange(n), m)
    person = np.tile(np.arange(1, m + 1), n)
    rot = np.stack([p.rotations for p in recording.people], axis=1).reshape(n * m, 3, 3)
    pos = np.stack([p.positions for p in recording.people], axis=1).reshape(n * m, 3)
    return PoseTable(frame.astype(np.int64), np.repeat(recording.times, m),
                     person.astype(np.int64), rot, pos, np.arange(n * m, dtype=np.int64) + 2,
                     "withme.synthetic.gaze")


def recording_config() -> StudyConfig:
    """The study configuration of generated recordings: the fixed targets by name, and the
    other people as one target, ``Other person`` (``person_*``)."""
    from withme.data.config import config_from_dict

    return config_from_dict({"name": "generated", "targets": {
        ROBOT: [ROBOT], OBJECT: [OBJECT], "Other person": ["person_*"]}},
        source="withme.synthetic.gaze.recording_config")


def truth_codes(recording: GeneratedRecording, person: GeneratedPerson) -> NDArray[np.int64]:
    """The generated focus of ``person`` per frame as focus codes of
    :func:`recording_config` (``0`` = no target)."""
    from withme.evaluation.frames import code_of

    config = recording_config()
    cache: dict[str | None, int] = {}
    out = np.empty(len(person.focus), dtype=np.int64)
    for i, f in enumerate(person.focus):
        if f not in cache:
            cache[f] = code_of(config, [] if f is None else [f])
        out[i] = cache[f]
    return out


def coded_first_third(recording: GeneratedRecording, person: GeneratedPerson
                      ) -> tuple[FloatArray, FloatArray, int]:
    """``withme scene fit --fit-until`` on a generated person: the generated focus codes
    (:func:`truth_codes`, as floats), the same with every frame from the first third on
    ``UNKNOWN`` (the coding to fit), and the first frame held out."""
    from withme.data.timeline import UNKNOWN

    truth = truth_codes(recording, person).astype(np.float64)
    cut = len(truth) // 3
    coded = truth.copy()
    coded[cut:] = UNKNOWN
    return truth, coded, cut
