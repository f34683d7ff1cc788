"""Attention models: from one person's head poses over time to their focus, per frame.

Three models, one interface (:class:`PersonAttention`, one object per person, fed in time
order; :func:`make_attention` builds it from :class:`AttentionSettings`):

``paper``
    The paper's rule exactly: :class:`~withme.attention.cone.AttentionField` (a cone of ``fov``
    degrees along the head's x axis, exact boxes, optional occlusion). No probabilities.
``eyehead``
    The gaze of :class:`~withme.attention.eyehead.EyeHeadModel` (the head's deviation from a moving
    reference, divided by the head's share of gaze shifts), and a cone about it with a
    tolerance per target: a target is in focus when the gaze misses its sphere (a box: its
    bounding sphere) by less than the target's ``tolerance`` degrees. With ``head_share = 1``
    and every tolerance ``fov / 2`` this is the paper's cone on spheres.
``probabilistic``
    The same gaze; a probability per target and for *no target* from the likelihoods of
    :mod:`withme.attention.probabilistic` (a target's Gaussian tolerance is ``tolerance /
    unfocused_at``, so that, one frame alone and with flat priors, a single target wins
    over *no target* exactly inside the cone), an optional prior for the phase's expected
    targets, and the forward filter of the documented transition model (mean episode
    ``dwell`` seconds). The focus is the most probable state.
``adaptive`` (the default)
    ``probabilistic``, with each target's direction as each person's gaze shows it (an
    offset per person and target) learnt online from their own head poses, each sample
    teaching the target nearest its gaze, following the eye-head reference, anchored where the
    person looked when a target's tracked direction moves, a learnt target's tolerance
    narrowing (:mod:`withme.attention.adaptive`); with no data yet it is
    ``probabilistic`` exactly.

Other models can be registered (:func:`~withme.attention.registry.register_model`, here as
``register_model``): the pipeline asks a model's
:class:`~withme.attention.registry.ModelSpec` (:attr:`AttentionSettings.spec`) what it
needs, never its name.

Eyes (``eyes=True``, ``--eyes``; ``eyehead`` and ``probabilistic``): where the face mesh
gives iris points and they can be trusted, the gaze is blended toward the eyes' own
direction (:mod:`withme.attention.eyes`: eye-in-head angles from the iris, weighted by the eye's
size, openness and visibility); with the eyes off it is the model's gaze unchanged.

Defaults and their sources: see the documentation's page "Attention models"
(docs/attention.md) and the modules :mod:`withme.attention.eyehead` and
:mod:`withme.attention.probabilistic`.
Only numpy: no file library.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from withme.attention.adaptive import AdaptSettings, PersonGaze, TargetOffsets
from withme.attention.cone import AttentionField, Focus, check_fov
from withme.attention.eyehead import (
    DEFAULT_REFERENCE_WINDOW,
    OPTICAL_UP,
    EyeHeadModel,
    Gaze,
    angles_rad,
    check_share,
    check_window,
    direction,
    pan_tilt,
    person_frame,
    wrap,
)
from withme.attention.eyes import EyeGazeModel, EyeSettings, eye_direction, fuse
from withme.attention.probabilistic import (
    DEFAULT_DWELL,
    DEFAULT_UNFOCUSED_AT,
    FocusFilter,
    check_positive,
)
from withme.attention.registry import ModelSpec, model_names, model_spec
from withme.attention.registry import register_model as register_model
from withme.attention.registry import unregister_model as unregister_model
from withme.defaults import DEFAULT_ATTENTION, DEFAULT_FOV
from withme.errors import ConfigurationError, WithmeError, collect
from withme.geometry.scene import Box, SceneView, Sphere

FloatArray = NDArray[np.float64]

#: Key of the *no target* probability in :attr:`FocusEstimate.probabilities`.
NO_TARGET: str = "none"
#: The head's share of gaze shifts of the default models (pan, tilt): Stiefelhagen & Zhu
#: (2002) measured 68.9 per cent of horizontal gaze carried by the head in meetings; tilt is
#: left to the head alone (see docs/attention.md for why, and for Idiap's 0.6 / 0.4).
DEFAULT_SHARE: tuple[float, float] = (0.69, 1.0)


@dataclass(frozen=True)
class AttentionSettings:
    """The attention model and its parameters (degrees, seconds).

    ``tolerance``: the angle by which the gaze may miss a target (default ``fov / 2``);
    ``tolerances``: per target name or label, overriding it; ``prior_weight``: how much more
    likely a priori the phase's expected targets are (1 = no prior). ``use_size=False``
    makes every target a point; ``occlusion`` is used by the ``paper`` model only;
    ``eyes``: blend the gaze toward the iris-based eye direction where it can be trusted
    (``eye_settings``: :class:`~withme.attention.eyes.EyeSettings`; needs poses with ``mesh`` and
    ``iris``, the ``mesh`` method with ``iris=True``); ``adapt``: how the ``adaptive``
    model learns each person's target offsets (:class:`~withme.attention.adaptive.AdaptSettings`);
    ``people``: fitted target offsets and tolerances by person name (``withme scene
    fit``, :class:`~withme.attention.adaptive.PersonGaze`), used by every model but ``paper``: the
    ``adaptive`` model starts from them, the others keep them.
    """

    model: str = DEFAULT_ATTENTION
    fov: float = DEFAULT_FOV
    use_size: bool = True
    occlusion: bool = False
    head_share: tuple[float, float] = DEFAULT_SHARE
    reference_window: float = DEFAULT_REFERENCE_WINDOW
    tolerance: float | None = None
    tolerances: Mapping[str, float] = field(default_factory=dict)
    unfocused_at: float = DEFAULT_UNFOCUSED_AT
    dwell: float = DEFAULT_DWELL
    prior_weight: float = 1.0
    up: tuple[float, float, float] = OPTICAL_UP
    eyes: bool = False
    eye_settings: EyeSettings = field(default_factory=EyeSettings)
    adapt: AdaptSettings = field(default_factory=AdaptSettings)
    people: Mapping[str, PersonGaze] = field(default_factory=dict)

    def __post_init__(self) -> None:
        problems: list[str] = []

        def check(fn: object, *args: object) -> object:
            try:
                return fn(*args)  # type: ignore[operator]
            except WithmeError as exc:
                problems.append(str(exc))
                return None

        spec = model_spec(self.model)
        if spec is None:
            problems.append(f"unknown attention model {self.model!r} "
                            f"(models: {', '.join(model_names())})")
        check(check_fov, self.fov)
        if self.occlusion and (spec is None or spec.gaze):
            problems.append(f"occlusion is only available with the 'paper' attention model, "
                            f"not {self.model!r} (--attention paper)")
        if self.eyes and spec is not None and not spec.gaze:
            problems.append("the eyes are not used by the 'paper' attention model (its rule "
                            "is the head's cone): use --attention eyehead or probabilistic")
        if not isinstance(self.eye_settings, EyeSettings):
            problems.append(f"'eye_settings' must be EyeSettings, not "
                            f"{type(self.eye_settings).__name__}")
        share = check(check_share, self.head_share)
        if share is not None:
            object.__setattr__(self, "head_share", share)
        check(check_window, self.reference_window)
        for where, value in [("tolerance", self.tolerance), *(
                (f"tolerance of {name!r}", v) for name, v in self.tolerances.items())]:
            if value is None:
                continue
            ok = isinstance(value, (int, float)) and math.isfinite(value) and 0 < value < 180
            if not ok:
                problems.append(f"Expected '{where}' above 0 and below 180 degrees, but got "
                                f"{value!r}")
        check(check_positive, self.unfocused_at, "unfocused_at")
        check(check_positive, self.dwell, "dwell")
        check(check_positive, self.prior_weight, "prior_weight")
        if problems:
            raise collect(problems, "Invalid attention settings", kind=ConfigurationError)

    @property
    def spec(self) -> ModelSpec:
        """What the pipeline asks of the model (:class:`~withme.attention.registry.ModelSpec`:
        gaze, filtered, learns, factory)."""
        spec = model_spec(self.model)
        if spec is None:  # unregistered since these settings were made
            raise ConfigurationError(
                f"Unknown attention model {self.model!r}; expected one of "
                f"{', '.join(model_names())}."
            )
        return spec

    def tolerance_of(self, name: str, label: str) -> float:
        """The tolerance (degrees) of a target, by its name, then its label, then the default."""
        if name in self.tolerances:
            return float(self.tolerances[name])
        if label in self.tolerances:
            return float(self.tolerances[label])
        return float(self.tolerance) if self.tolerance is not None else self.fov / 2.0


class FocusEstimate(NamedTuple):
    """One person's focus in one frame.

    ``focus``: the targets in focus (``None`` = unknown, no head); ``probabilities``: per
    target name and :data:`NO_TARGET`, summing to 1 (``None`` for the hard models or without
    a head); ``gaze``: the estimated gaze (``None`` for the paper's model or without a head).
    """

    focus: Focus | None
    probabilities: Mapping[str, float] | None = None
    gaze: Gaze | None = None


def bounding_radius(shape: object) -> float:
    """The radius (m) of the sphere the gaze models use for a target: a sphere's own, a
    box's half diagonal, 0 for a point (``None``)."""
    if isinstance(shape, Sphere):
        return float(shape.radius)
    if isinstance(shape, Box):
        return float(np.linalg.norm(shape.half))
    return 0.0


class _Geometry(NamedTuple):
    names: tuple[str, ...]
    labels: tuple[str, ...]
    keep: NDArray[np.int64] | None
    radii: FloatArray
    tol: FloatArray
    inv_sigma: FloatArray
    shapes: object


class PersonAttention:
    """The attention model of one person; call :meth:`update` once per frame, in time order.

    Targets may come and go between frames (people entering the view): a target new to the
    probabilistic model starts with the share of a uniform distribution.
    """

    def __init__(self, settings: AttentionSettings | None = None,
                 person: str | None = None) -> None:
        s = settings or AttentionSettings()
        fitted = s.people.get(person) if person is not None else None
        if fitted is not None and fitted.tolerance is not None and s.tolerance is None:
            s = replace(s, tolerance=fitted.tolerance)  # the person's fitted tolerance
        self.settings = s
        spec = self._spec = s.spec
        self._field = AttentionField(s.fov, s.use_size, s.occlusion)
        self._eyes = EyeHeadModel(s.head_share, s.reference_window, s.up)
        self._iris = EyeGazeModel(s.eye_settings) if s.eyes else None
        #: The person's target offsets: learnt (``adaptive``), or fitted and kept.
        self._offsets = (TargetOffsets(s.adapt, fitted, learn=spec.learns,
                                       shift=(1.0 - 1.0 / s.head_share[0],
                                              1.0 - 1.0 / s.head_share[1]))
                         if spec.learns or (fitted is not None and spec.gaze)
                         else None)
        #: Learnt targets narrow their tolerance (AdaptSettings.narrow), unless the person's
        #: tolerance was fitted (``withme scene fit`` chose it for the fitted offsets).
        self._narrow = (self._offsets is not None and spec.learns and s.adapt.narrow < 1.0
                        and (fitted is None or fitted.tolerance is None))
        #: Whether the offsets use the targets' directions (AdaptSettings.anchor), and the
        #: directions (pan, tilt; degrees) of the last frame's targets.
        self._tracks_targets = bool(s.adapt.anchor)
        self._directions: dict[str, tuple[float, float]] | None = None
        self._filter: FocusFilter | None = None
        self._names: tuple[str, ...] = ()
        self._cache: dict[tuple[object, ...], _Geometry] = {}
        self._none = math.exp(-0.5 * self.settings.unfocused_at ** 2)

    @property
    def eye_head(self) -> EyeHeadModel:
        """The person's eye-head model (:class:`~withme.attention.eyehead.EyeHeadModel`): the
        gaze from the head pose and its moving reference, with this model's settings."""
        return self._eyes

    def _geometry(self, view: SceneView, skip: int | None) -> _Geometry:
        """The targets of the view but ``skip``: names, labels, the rows kept (``None``: all),
        radius (m; a box's bounding sphere, 0 for a point), tolerance (degrees) and
        ``unfocused_at / tolerance`` (per radian); cached while the names, labels, shapes
        and ``skip`` stay the same."""
        key = (view.names, view.labels, tuple(map(id, view.shapes)), skip)
        cached = self._cache.get(key)
        if cached is None:
            rows = [k for k in range(len(view.names)) if k != skip]
            names = tuple(view.names[k] for k in rows)
            labels = tuple(view.labels[k] for k in rows)
            radii = np.array([bounding_radius(view.shapes[k]) if self.settings.use_size else 0.0
                              for k in rows], dtype=np.float64)
            tol = np.array([self.settings.tolerance_of(n, lab)
                            for n, lab in zip(names, labels, strict=True)], dtype=np.float64)
            if len(self._cache) > 64:
                self._cache.clear()
            keep = None if len(rows) == len(view.names) else np.array(rows, dtype=np.int64)
            inv_sigma = self.settings.unfocused_at / np.radians(tol)
            # the shapes are kept so that their ids stay valid keys
            cached = self._cache[key] = _Geometry(names, labels, keep, radii, tol, inv_sigma,
                                                  view.shapes)
        return cached

    def _reindex(self, names: tuple[str, ...], t: float) -> FocusFilter:
        """The filter over ``names`` (+ no target), carrying the belief of known names."""
        old = self._filter
        new = FocusFilter(len(names), self.settings.dwell)
        if old is not None:
            belief = old.belief
            where = {n: i for i, n in enumerate(self._names)}
            alpha = np.full(len(names) + 1, 1.0 / (len(names) + 1))
            for j, n in enumerate(names):
                if n in where:
                    alpha[j] = belief[where[n]]
            alpha[-1] = belief[-1]
            new.restore(alpha / alpha.sum(), old.time)
        self._filter, self._names = new, names
        return new

    def update(
        self,
        t: float,
        head: object | None,
        view: SceneView,
        expected: Collection[str] = (),
        skip: int | None = None,
    ) -> FocusEstimate:
        """The focus at time ``t`` (s) of a head pose (``HeadPose`` or ``T_camera_face``;
        ``None`` = not seen) over the targets of ``view`` but target ``skip`` (the person's
        own head); ``expected``: names of the targets the task phase expects (the prior)."""
        s, spec = self.settings, self._spec
        if not spec.gaze:
            return FocusEstimate(self._field.focus(head, view, skip=skip))
        g = self._geometry(view, skip)
        filt = self._filter
        if spec.filtered and (filt is None or g.names != self._names):
            filt = self._reindex(g.names, t)
        if head is None:
            if filt is not None:
                filt.update(t, None)
            return FocusEstimate(None)
        rotation = getattr(head, "rotation", None)
        position = getattr(head, "translation", None)
        if rotation is None or position is None:
            raise ConfigurationError(
                f"Expected a head pose (HeadPose or Transform), but got {type(head)!r}."
            )
        gaze = self._eyes.update(t, rotation, position)
        if self._iris is not None:
            eyes = self._iris.update(t, head)
            direction = fuse(gaze.direction, eye_direction(rotation, eyes), eyes.weight)
            gaze = gaze._replace(direction=direction, eyes=eyes)
        n = len(g.names)
        if not n:
            if filt is not None:
                filt.update(t, np.ones(1))
            probs = {NO_TARGET: 1.0} if spec.filtered else None
            return FocusEstimate(Focus(), probs, gaze)
        positions = view.positions if g.keep is None else view.positions[g.keep]
        misses: dict[str, tuple[float, float]] | None = None
        raw = positions
        if self._offsets is not None:
            positions, misses = self._offset_positions(gaze, positions, g.names)
        centre, miss = angles_rad(gaze, positions, g.radii)
        if not spec.filtered:  # a cone about the gaze (eyehead)
            hits = np.flatnonzero(miss < np.radians(g.tol))
            hits = hits[np.argsort(centre[hits], kind="stable")]
            focus = Focus(tuple(g.names[k] for k in hits), tuple(g.labels[k] for k in hits),
                          tuple(math.degrees(centre[k]) for k in hits))
            return FocusEstimate(focus, None, gaze)
        assert filt is not None
        lik = np.empty(n + 1)  # = focusprob.likelihoods, in radians
        z = miss * g.inv_sigma
        if self._narrow and self._offsets is not None:
            # a target whose offset is learnt has a narrower tolerance (AdaptSettings.narrow)
            z = z / np.array([self._offsets.tolerance_share(name) for name in g.names])
        np.exp(-0.5 * z * z, out=lik[:n])
        lik[n] = self._none
        prior = None
        if expected and s.prior_weight != 1.0:
            prior = np.ones(lik.size)
            for k, name in enumerate(g.names):
                if name in expected:
                    prior[k] = s.prior_weight
        post = filt.update(t, lik, prior)
        assert post is not None
        if misses is not None and self._offsets is not None:
            self._offsets.learn(t, misses, self._teaching(gaze, raw, g, post[:n]),
                                gaze.reference, self._directions)
        best = int(np.argmax(post))
        if best == n:
            focus = Focus()
        else:
            focus = Focus((g.names[best],), (g.labels[best],), (math.degrees(centre[best]),))
        probs = dict(zip((*g.names, NO_TARGET), post.tolist(), strict=True))
        return FocusEstimate(focus, probs, gaze)


    def _offset_positions(
        self, gaze: Gaze, positions: FloatArray, names: tuple[str, ...]
    ) -> tuple[FloatArray, dict[str, tuple[float, float]]]:
        """The targets where this person's gaze goes when they look at them (each turned by
        its offset, at its distance), and each target's miss vector (gaze minus target,
        pan and tilt in degrees, the offset not included: what the M step learns)."""
        assert self._offsets is not None
        frame = person_frame(gaze.origin, gaze.up)
        rel = positions - gaze.origin
        dist = np.sqrt(np.einsum("ij,ij->i", rel, rel))
        angles = pan_tilt(rel, frame)
        g_pan, g_tilt = pan_tilt(gaze.direction, frame).tolist()
        out = np.array(positions, dtype=np.float64, copy=True)
        misses: dict[str, tuple[float, float]] = {}
        tracked = self._tracks_targets
        directions: dict[str, tuple[float, float]] | None = {} if tracked else None
        for k, name in enumerate(names):
            pan, tilt = float(angles[k, 0]), float(angles[k, 1])
            misses[name] = (wrap(g_pan - pan), g_tilt - tilt)
            if directions is not None:
                directions[name] = (pan, tilt)
            o_pan, o_tilt = self._offsets.offset(name, gaze.reference,
                                                 (pan, tilt) if tracked else None)
            if o_pan or o_tilt:
                shifted = (pan + o_pan, min(max(tilt + o_tilt, -89.0), 89.0))
                out[k] = gaze.origin + dist[k] * direction(shifted, frame)
        self._directions = directions
        return out, misses

    def _teaching(self, gaze: Gaze, raw: FloatArray, g: _Geometry, post: FloatArray
                  ) -> dict[str, float]:
        """The weight with which this sample teaches each target its offset: with
        ``assign="nearest"`` (the default) the target nearest the gaze before any offset,
        when the gaze misses it by less than twice its tolerance; with ``"posterior"`` the
        filter's posterior (EM proper: open to a target taking over another's looks)."""
        if self.settings.adapt.assign == "posterior":
            return dict(zip(g.names, post.tolist(), strict=True))
        _, miss = angles_rad(gaze, raw, g.radii)
        k = int(np.argmin(miss))
        gate = self.settings.adapt.gate * math.radians(float(g.tol[k]))
        return {g.names[k]: 1.0} if float(miss[k]) < gate else {}

    def offset(self, name: str) -> tuple[float, float] | None:
        """The current offset (pan, tilt; degrees) of target ``name`` for this person
        (learnt or fitted), ``None`` for a model without offsets."""
        return None if self._offsets is None else self._offsets.offset(name)


def gaze_json(gaze: Gaze | None) -> dict[str, object] | None:
    """A gaze for the JSON logs: ``pan``, ``tilt`` (degrees, the person frame of
    :mod:`withme.attention.eyehead`: pan + toward the person's left, tilt + up), ``head``: the
    head's
    pan and tilt, ``eyes``: the eye-in-head ``yaw``, ``pitch`` (degrees, the head frame) and
    ``weight`` in [0, 1], or ``None`` when the eyes are not used."""
    if gaze is None:
        return None
    pan, tilt = gaze.pan_tilt
    eyes = gaze.eyes
    return {
        "pan": round(pan, 2),
        "tilt": round(tilt, 2),
        "head": [round(gaze.head[0], 2), round(gaze.head[1], 2)],
        "eyes": None if eyes is None else {
            "yaw": round(float(eyes.yaw), 2), "pitch": round(float(eyes.pitch), 2),
            "weight": round(float(eyes.weight), 3)},
    }


def make_attention(settings: AttentionSettings | None = None,
                   person: str | None = None) -> PersonAttention:
    """A fresh attention model of the person named ``person``, by the factory of the
    settings' model (:attr:`AttentionSettings.spec`; the built-in models:
    :class:`PersonAttention`)."""
    s = settings or AttentionSettings()
    made: PersonAttention = s.spec.load()(s, person)
    return made


def with_scene_gaze(settings: AttentionSettings, scene: object) -> AttentionSettings:
    """``settings`` with the fitted gaze of a scene file's people (``[attention.people]``,
    :attr:`withme.geometry.scene.Scene.fitted_gaze`) for those it does not name itself."""
    fitted = getattr(scene, "fitted_gaze", None)
    if not fitted:
        return settings
    return replace(settings, people={**fitted, **settings.people})
