"""The online core: the head poses of one frame -> persons -> focus -> with-me-ness.

:class:`OnlineCore` takes a :class:`~withme.geometry.scene.Scene` and a
:class:`~withme.data.config.StudyConfig` (objects, no paths) and, frame by frame
(:meth:`OnlineCore.step` on poses, :meth:`OnlineCore.process` on an image), returns a
:class:`TrackFrame` with one :class:`PersonFrame` per person: the persons in view and, as
*unknown*, the known persons out of view. Outputs (:mod:`withme.pipeline.outputs`) consume frames;
the core knows no file, stream or window.

The person model:

* every face followed gets a person id (:mod:`withme.people.identity`: stable, never reused);
* a person whose head (the sellion) is in a seat of the scene takes the seat's role, once
  and for the session, unless another person holds it already; their **name** is the role,
  else ``person_<id>`` (the name as a target, and the one the analyses give them; the tables
  key every person ``person_<id>`` and give the role in a column of its own, see
  :mod:`withme.io.tracklogs`);
* every person in view is a moving target for the others: a sphere of
  :data:`HEAD_RADIUS` m centred :data:`HEAD_CENTRE_BEHIND` m behind the sellion, named by
  the person's name. Nobody is a target of their own attention;
* a person's ``targets`` are the study targets in focus (scene targets through the
  configuration's labels, and people whose role the configuration knows) plus the names of
  other people the configuration does not know (``person_<id>``), ranked by the angle to
  the cone's axis, without repeats; ``None`` = unknown (out of view), ``()`` = other;
* each person has their own :class:`~withme.withmeness.hard.OnlineWithmeness` (over the study
  targets only: a person the configuration does not know counts as *other*); the phase is
  the task's, common to all.

Units: seconds, metres, degrees; poses are ``T_camera_face`` in the camera's optical frame.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from withme.attention.cone import AttentionField, Focus
from withme.attention.eyehead import Gaze
from withme.attention.models import (
    AttentionSettings,
    PersonAttention,
    gaze_json,
    make_attention,
    with_scene_gaze,
)
from withme.data.cells import PERSON_PREFIX  # name prefix of a person without a role
from withme.data.config import StudyConfig
from withme.data.phases import PhaseFeed
from withme.defaults import DEFAULT_FOV, DEFAULT_MAX_PEOPLE, MAX_HOLD
from withme.errors import ConfigurationError, WithmeError, WithmeWarning, collect
from withme.geometry.scene import Scene, SceneView, Sphere
from withme.people.identity import Appearance, PersonTracker
from withme.withmeness.expected import OnlineExpectedWithmeness
from withme.withmeness.hard import OnlineUpdate, OnlineWithmeness

Image = NDArray[np.uint8]

#: Radius of a person's head as a target, metres (half an adult head's length, about 20 cm
#: glabella to back of the head in anthropometric tables).
HEAD_RADIUS = 0.10
#: The head target's centre lies this far behind the sellion, along the face's -x, metres.
HEAD_CENTRE_BEHIND = 0.10


def person_name(person: int, role: str | None = None) -> str:
    """The name of a person in logs and as a target: the role, else ``person_<id>``."""
    return role if role is not None else f"{PERSON_PREFIX}{person}"


# -- configuration and scene ---------------------------------------------------------------
def default_config(scene: Scene) -> StudyConfig:
    """The preset named like the scene if there is one, else the scene's labels and seat
    roles as targets (without phases: W stays undefined)."""
    from withme.data.config import PRESETS, load_preset

    if scene.name in PRESETS:
        return load_preset(scene.name)
    labels = list(dict.fromkeys([*scene.labels, *scene.roles]))
    return StudyConfig(name=scene.name, targets=tuple(labels), source=f"scene {scene.source}")


def target_map(scene: Scene, config: StudyConfig) -> dict[str, tuple[str, ...]]:
    """Scene target or seat role -> the study targets it stands for, through the
    configuration's labels.

    A label or role the configuration does not know (or that means *unknown*) is an error
    (every one at once); a label meaning *other* makes a target that counts as no target.
    """
    out: dict[str, tuple[str, ...]] = {}
    problems: list[str] = []
    for name in scene.targets:
        label = scene.frames[name].target_label
        meaning = config.resolve(label) if config.knows(label) else None
        if meaning is None:
            shown = f"label {label!r}" if label != name else "its name"
            where = scene.where(name) if name in scene.lines else ""
            problems.append(
                f"{where}scene target {name!r}: {shown} is not a target of the configuration "
                f"(targets: {', '.join(config.targets)}); give it a 'label'"
            )
        else:
            out[name] = meaning
    for seat, role in zip(scene.seats, scene.roles, strict=True):
        meaning = config.resolve(role) if config.knows(role) else None
        if meaning is None:
            problems.append(
                f"{scene.where(seat)}seat {seat!r}: role {role!r} is not a target of the "
                f"configuration {config.source} (targets: {', '.join(config.targets)})"
            )
        else:
            out[role] = meaning
    if problems:
        raise collect(
            problems,
            f"Scene {scene.source} does not fit configuration {config.source}",
            kind=ConfigurationError,
        )
    return out


# -- the per-frame results ------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class PersonFrame:
    """One person in one frame.

    ``person`` is the id (an int, never reused in a session), ``name`` the role or
    ``person_<id>``. ``pose`` is the ``HeadPose`` (``None``: a known person out of view);
    ``focus`` the scene targets and people in the cone (:class:`~withme.attention.cone.Focus`,
    ``None`` = unknown), ``targets`` what the logs say (see the module docstring),
    ``update`` the person's online W after this frame; ``probabilities`` the probabilistic
    attention model's, per target name and ``"none"`` (``None`` for the other models and
    out of view); ``expected`` the person's expected W after this frame, from the
    probabilities (:class:`~withme.withmeness.expected.OnlineExpectedWithmeness`; ``None`` for
    the other models); ``gaze`` the attention model's estimated gaze
    (:class:`~withme.attention.eyehead.Gaze`, with the eyes' estimate when they are used; ``None``
    for the paper's model and out of view).
    """

    person: int
    name: str
    role: str | None
    pose: Any | None
    focus: Focus | None
    targets: tuple[str, ...] | None
    update: OnlineUpdate
    probabilities: Mapping[str, float] | None = None
    expected: OnlineUpdate | None = None
    gaze: Gaze | None = None

    @property
    def in_view(self) -> bool:
        return self.pose is not None

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (one person of a ``--json-lines`` record)."""
        u = self.update
        head = None
        if self.pose is not None:
            yaw, pitch, roll = self.pose.angles
            head = {
                "face": int(self.pose.face_id),
                "yaw": round(yaw, 2),
                "pitch": round(pitch, 2),
                "roll": round(roll, 2),
                "position": [round(float(v), 4) for v in self.pose.translation],
            }
        return {
            "person": self.person,
            "name": self.name,
            "role": self.role,
            "head": head,
            "focus": None if self.targets is None else list(self.targets),
            "in_cone": None if self.focus is None else list(self.focus.targets),
            "angles": None if self.focus is None else [round(a, 2) for a in self.focus.angles],
            "probabilities": None if self.probabilities is None else {
                k: round(v, 4) for k, v in self.probabilities.items()},
            "gaze": gaze_json(self.gaze),
            "w_expected": None if self.expected is None or math.isnan(self.expected.w)
            else round(self.expected.w, 6),
            "w": None if math.isnan(u.w) else round(u.w, 6),
            "d_w": round(u.d_w, 4),
            "d_e": round(u.d_e, 4),
        }


@dataclass(frozen=True, eq=False)
class TrackFrame:
    """What the core found in one frame.

    ``index`` (frame number) and ``t`` (seconds, rounded to 0.1 ms as logged); ``poses``
    every face the estimator gave; ``persons`` the persons in view (largest face first),
    then the known persons out of view (by id); ``view`` the scene's targets and the
    people's heads in the camera's optical frame; ``phase`` the task phase after this
    frame's changes, ``phase_changes`` those changes ``(t, phase)`` as to be logged;
    ``cut`` a shot cut before this frame; ``image`` the BGR frame (``None`` from
    :meth:`OnlineCore.step` without one) and ``camera`` its intrinsics when known, for
    outputs that draw.
    """

    index: int
    t: float
    poses: list[Any]
    persons: tuple[PersonFrame, ...]
    view: SceneView
    phase: str | None = None
    phase_changes: tuple[tuple[float, str | None], ...] = ()
    cut: bool = False
    image: Image | None = None
    camera: Any = None

    @property
    def in_view(self) -> tuple[PersonFrame, ...]:
        """The persons in view (largest face first)."""
        return tuple(p for p in self.persons if p.pose is not None)

    def person(self, key: int | str) -> PersonFrame | None:
        """A person by id or by name, or ``None``."""
        for p in self.persons:
            if p.person == key or p.name == key:
                return p
        return None

    @property
    def image_size(self) -> tuple[int, int] | None:
        """(width, height) of the frame, pixels, when it came with one."""
        if self.image is None:
            return None
        return int(self.image.shape[1]), int(self.image.shape[0])

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (the ``--json-lines`` record)."""
        return {
            "frame": self.index,
            "t": round(self.t, 4),
            "faces": len(self.poses),
            "phase": self.phase,
            "cut": self.cut,
            "persons": [p.to_json() for p in self.persons],
        }


# -- the core -------------------------------------------------------------------------------
class OnlineCore:
    """Head poses of a frame -> persons -> focus -> with-me-ness, for every person.

    ``scene`` and ``config`` are objects (see :func:`default_config` for a scene without a
    configuration). ``estimator``: any object with ``estimate(frame_bgr, t) ->
    list[HeadPose]``, used by :meth:`process` (:meth:`step` takes poses). ``persons``: the
    :class:`~withme.people.identity.PersonTracker` (default: ``max_people`` at once,
    ``appearance`` for re-identification, at most ``describe_budget`` face descriptors a frame,
    ``None``: no bound; ``withme track`` and ``withme ros`` give
    :data:`~withme.defaults.DESCRIBE_BUDGET`); ``cuts``: an object with ``is_cut(image) ->
    bool`` (shot cuts, see :mod:`withme.people.appearance`), or ``None``. ``fov`` (degrees),
    ``use_size`` and ``occlusion`` are the options of
    :class:`~withme.attention.cone.AttentionField`; ``attention``: the attention model
    (:mod:`withme.attention.models`: a name or :class:`AttentionSettings`; default
    ``probabilistic``; ``"paper"`` is the cone alone); W is over ``window`` seconds (default: the
    configuration's), on the configuration's tick, holding samples ``max_hold`` s.
    """

    def __init__(
        self,
        scene: Scene,
        config: StudyConfig | None = None,
        *,
        estimator: Any = None,
        max_people: int = DEFAULT_MAX_PEOPLE,
        appearance: Appearance | None = None,
        persons: PersonTracker | None = None,
        describe_budget: int | None = None,
        cuts: Any = None,
        fov: float = DEFAULT_FOV,
        use_size: bool = True,
        occlusion: bool = False,
        window: float | None = None,
        max_hold: float = MAX_HOLD,
        phases: PhaseFeed | None = None,
        attention: str | AttentionSettings | None = None,
    ) -> None:
        if not isinstance(scene, Scene):
            raise WithmeError(f"Expected a Scene, but got {type(scene).__name__}.")
        self.scene = scene
        self.config = default_config(scene) if config is None else config
        self.targets_of = target_map(self.scene, self.config)
        self.attention_settings = with_scene_gaze(
            attention_settings(attention, fov, use_size, occlusion), scene)
        a = self.attention_settings
        self.attention = AttentionField(a.fov, a.use_size, a.occlusion)
        self._models: dict[int, PersonAttention] = {}  # person id -> attention model
        self.window = self.config.window if window is None else float(window)
        self.max_hold = float(max_hold)
        self.phases = phases or PhaseFeed()
        self.estimator = estimator
        self.persons = persons or PersonTracker(max_people, appearance,
                                                describe_budget=describe_budget)
        self.cuts = cuts
        self._online: dict[int, OnlineWithmeness] = {}
        self._online_expected: dict[int, OnlineExpectedWithmeness] = {}  # probabilistic model
        self._study_index: dict[tuple[str, ...], np.ndarray] = {}  # names -> study target
        self._roles: dict[int, str] = {}  # person id -> role (sticky)
        self._last_t = -math.inf
        self._next_tick = 0  # first tick of the grid not yet final
        self._phase: str | None = None
        self._phase_asked = 0.0  # when the current phase was asked to start, seconds
        self._unknown_phases: set[str] = set()
        self._head = Sphere(HEAD_RADIUS)

    # -- phases ----------------------------------------------------------------------------
    def set_phase(self, t: float | None, phase: str | None) -> None:
        """A phase change (applied before the next frame at or after ``t`` seconds;
        ``None`` = at the next frame)."""
        self.phases.push(phase, t)

    def _apply_phases(self, t: float) -> list[tuple[float, str | None]]:
        changes: list[tuple[float, str | None]] = []
        dt = self.config.tick
        for when, phase in self.phases.due(t):
            if phase is not None and phase not in self.config.phases:
                if phase not in self._unknown_phases:
                    self._unknown_phases.add(phase)
                    from withme.io.files import shorten

                    warnings.warn(
                        f"phase {shorten(phase)} is not in the configuration: no target is "
                        "expected",
                        WithmeWarning,
                        stacklevel=3,
                    )
            # a late live change happens now, from the first tick that is not yet final:
            # log the time asked for unless that tick was final already
            asked = max(when, self._last_t)
            tick = max(math.ceil(asked / dt - 1e-6), self._next_tick)
            starts = tick * dt
            for online in (*self._online.values(), *self._online_expected.values()):
                online.set_phase(asked, phase)
            at = asked if starts - asked < dt - 1e-9 else round(starts, 4)
            changes.append((at, phase))
            self._phase, self._phase_asked = phase, asked
        return changes

    def _withmeness(self, person: int, t: float) -> OnlineWithmeness:
        online = self._online.get(person)
        if online is None:
            online = OnlineWithmeness(self.config.targets, self.config.phases,
                                      window=self.window, dt=self.config.tick,
                                      max_hold=self.max_hold)
            if self._phase is not None:  # the current phase, from when it started
                online.set_phase(self._phase_asked, self._phase)
            self._online[person] = online
            if self.attention_settings.spec.filtered:
                expected = OnlineExpectedWithmeness(
                    self.config.targets, self.config.phases, window=self.window,
                    dt=self.config.tick, max_hold=self.max_hold)
                if self._phase is not None:
                    expected.set_phase(self._phase_asked, self._phase)
                self._online_expected[person] = expected
        return online

    def _expected_w(
        self, person: int, t: float, probabilities: Mapping[str, float] | None
    ) -> OnlineUpdate | None:
        """The person's expected W after this frame (probabilistic model only): each
        target's probability goes to the study target it stands for (the first, if it
        stands for several), people the configuration does not know to *no target*."""
        online = self._online_expected.get(person)
        if online is None:
            return None
        if probabilities is None:
            return online.update_vector(t, None)
        names = tuple(probabilities)
        dest = self._study_index.get(names)
        if dest is None:
            none = len(self.config.targets)
            where = {name: k for k, name in enumerate(self.config.targets)}
            index = []
            for name in names:
                mapped = self.targets_of.get(name, (name,) if name in where else ())
                index.append(where[mapped[0]] if mapped else none)
            if len(self._study_index) > 256:
                self._study_index.clear()
            dest = self._study_index[names] = np.array(index, dtype=np.int64)
        values = np.fromiter(probabilities.values(), dtype=np.float64, count=len(names))
        vector = np.bincount(dest, weights=values,
                             minlength=len(self.config.targets) + 1).astype(np.float64)
        return online.update_vector(t, vector)

    # -- frames ----------------------------------------------------------------------------
    def process(self, image: Image, t: float, index: int = 0, camera: Any = None) -> TrackFrame:
        """Run the estimator on one BGR frame at time ``t`` (seconds, increasing), then
        :meth:`step`. ``camera``: the frame's intrinsics, for outputs that draw (default:
        the estimator's ``camera_for(image)`` when it has one)."""
        if self.estimator is None:
            raise WithmeError("OnlineCore.process needs an estimator (or call step with poses).")
        poses = self.estimator.estimate(image, t)
        if camera is None and hasattr(self.estimator, "camera_for"):
            camera = self.estimator.camera_for(image)
        return self.step(poses, t, index, image=image, camera=camera)

    def step(
        self,
        poses: Sequence[Any],
        t: float,
        index: int = 0,
        *,
        image: Image | None = None,
        camera: Any = None,
        ids: Sequence[int] | None = None,
    ) -> TrackFrame:
        """Focus and W of every person from the head poses of one frame.

        ``poses``: ``HeadPose``-like objects (``rotation``, ``translation``, ``box``,
        ``face_id``, ``angles``); ``t`` in seconds, in time order; ``image`` (BGR, optional)
        for the shot-cut detector and re-identification by appearance. ``ids``: the person
        id of each pose, when known already (e.g. from a pose table): then no
        re-identification happens.
        """
        t = round(float(t), 4)  # the precision of the logs, so that analyze sees the same
        if not math.isfinite(t) or t < self._last_t:
            raise WithmeError(
                f"Frames must come in time order, but got t={t} s after {self._last_t} s."
            )
        changes = self._apply_phases(t)
        self._last_t = t
        cut = bool(image is not None and self.cuts is not None and self.cuts.is_cut(image))
        if ids is None:
            assigned = self.persons.assign(poses, t, image, cut)
        else:
            if len(ids) != len(poses):
                raise WithmeError(f"Expected one person id per pose, got {len(ids)} ids for "
                                  f"{len(poses)} poses.")
            assigned = list(zip((int(i) for i in ids), poses, strict=True))
        view, names = self._view(self.scene.view(t), assigned, t)
        n_scene = len(self.scene.targets)
        persons: list[PersonFrame] = []
        seen: set[int] = set()
        for k, (pid, pose) in enumerate(assigned):
            seen.add(pid)
            # nobody is their own target: their head is skipped
            focus, probabilities, gaze = self._focus(pid, pose, view, n_scene + k, t)
            assert focus is not None
            targets = self._targets(focus)
            update = self._withmeness(pid, t).update(t, self._codes(targets))
            persons.append(PersonFrame(pid, names[k], self._roles.get(pid), pose, focus,
                                       targets, update, probabilities,
                                       self._expected_w(pid, t, probabilities), gaze))
        for pid in sorted(self._online):
            if pid not in seen:
                if pid in self._models:  # out of view: the model only predicts
                    self._models[pid].update(t, None, view)
                update = self._online[pid].update(t, None)
                persons.append(PersonFrame(pid, person_name(pid, self._roles.get(pid)),
                                           self._roles.get(pid), None, None, None, update,
                                           None, self._expected_w(pid, t, None)))
        self._next_tick = max(self._next_tick,
                              math.floor(t / self.config.tick + 1e-6) + 1)
        return TrackFrame(index, t, list(poses), tuple(persons), view, self._phase,
                          tuple(changes), cut, image, camera)

    def _view(
        self, base: SceneView, assigned: list[tuple[int, Any]], t: float
    ) -> tuple[SceneView, list[str]]:
        """The scene's targets plus the heads of the persons in view; their names."""
        names: list[str] = []
        centres = np.zeros((len(assigned), 3))
        held = set(self._roles.values())
        for k, (pid, pose) in enumerate(assigned):
            sellion = np.asarray(pose.translation, dtype=np.float64).reshape(3)
            if pid not in self._roles and self.scene.seats:
                role = self.scene.seat_at(sellion, t)
                if role is not None and role not in held:
                    self._roles[pid] = role
                    held.add(role)
            names.append(person_name(pid, self._roles.get(pid)))
            rotation = np.asarray(pose.rotation, dtype=np.float64)
            centres[k] = sellion - HEAD_CENTRE_BEHIND * rotation[:, 0]
        if not assigned:
            return base, names
        return base.extended(names, names, centres, [self._head] * len(assigned)), names

    def _focus(
        self, pid: int, pose: Any, view: SceneView, skip: int, t: float
    ) -> tuple[Focus | None, Mapping[str, float] | None, Gaze | None]:
        """A person's focus, probabilities and gaze by the attention model; target ``skip``
        of the view (their own head) is not theirs."""
        settings = self.attention_settings
        if not settings.spec.gaze:  # the paper's cone of the head
            return self.attention.focus(pose, view, skip=skip), None, None
        model = self._models.get(pid)
        if model is None:
            model = self._models[pid] = make_attention(
                settings, person_name(pid, self._roles.get(pid)))
        expected: tuple[str, ...] = ()
        if settings.prior_weight != 1.0 and self._phase is not None:
            wanted = set(self.config.phases.get(self._phase, ()))
            expected = tuple(n for n in view.names
                             if wanted & set(self.targets_of.get(n, (n,))))
        est = model.update(t, pose, view, expected, skip=skip)
        return est.focus, est.probabilities, est.gaze

    def _targets(self, focus: Focus) -> tuple[str, ...]:
        """The names logged for a focus: study targets, and unknown people by name."""
        out: list[str] = []
        for name in focus.targets:
            mapped = self.targets_of.get(name)
            if mapped is None:
                out.append(name)  # a person the configuration does not know
            else:
                out.extend(mapped)
        return tuple(dict.fromkeys(out))

    def _codes(self, targets: tuple[str, ...]) -> tuple[str, ...]:
        """The study targets among logged names (people without a known role drop out)."""
        known = self.config.targets
        return tuple(n for n in targets if n in known)


def attention_settings(
    attention: str | AttentionSettings | None,
    fov: float = DEFAULT_FOV,
    use_size: bool = True,
    occlusion: bool = False,
) -> AttentionSettings:
    """The settings of an attention model given by name (``None``: the default model) with
    the cone's options, or the settings given."""
    if isinstance(attention, AttentionSettings):
        return attention
    if attention is None:
        return AttentionSettings(fov=fov, use_size=use_size, occlusion=occlusion)
    return AttentionSettings(attention, fov=fov, use_size=use_size, occlusion=occlusion)
