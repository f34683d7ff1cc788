"""Fitting a scene's attention to data: where each person's gaze goes for each target.

Each person's estimated gaze (the eye-head model of :mod:`withme.attention.eyehead`) misses a target
they look at by an angle that stays much the same look after look: their own way of turning
the head, a posture, the tracker's bias. :mod:`withme.attention.adaptive` calls it the target's
**offset** for that person (pan and tilt, degrees). :func:`fit_unsupervised` and
:func:`fit_supervised` fit every person's offsets to a pose table, the targets being the
scene's and the other people's heads, as the online core sees them:

* **with a coding** (the coded target of some frames): each target's offset is the mean
  miss vector of the frames coded on it (with a weak prior at no offset,
  :data:`SUPERVISED_PRIOR_SECONDS`), its standard error the spread over the square root of
  the frames; then the person's tolerance (degrees) that makes the model agree best with
  the coded frames (:data:`TOLERANCES`), when at least ``min_frames`` frames are coded on
  no target (else the model's tolerance stays: without such frames the coding says nothing
  of where a look at a target ends);
* **without a coding**: expectation-maximisation over the model's states (the targets and
  *no target*), the E step the forward-backward posteriors of :mod:`withme.attention.probabilistic`
  with
  the current offsets, the M step the posterior-weighted mean miss vectors with the
  ``adaptive`` model's prior (:data:`withme.attention.adaptive.DEFAULT_PRIOR_SECONDS`), iterated
  until
  no offset moves more than :data:`CONVERGED` degrees (at most :data:`MAX_ITERATIONS`
  times): the batch form of the ``adaptive`` model, the MAP adaptation of the head-pose
  means of Ba & Odobez (2009, IEEE TSMC-B 39(1)).

:func:`focus_codes` runs an attention model with fitted offsets over the same samples, for
the fit report's before / after agreement. No file formats here (see ``withme scene fit``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from withme.attention.adaptive import (
    DEFAULT_PRIOR_SECONDS,
    MAX_OFFSET,
    MAX_SAMPLE_WEIGHT,
    PersonGaze,
)
from withme.attention.eyehead import EyeHeadModel, pan_tilt, person_frame, wrap
from withme.attention.models import AttentionSettings, PersonAttention, bounding_radius
from withme.attention.probabilistic import forward, forward_backward
from withme.data.config import StudyConfig
from withme.data.poses import PoseTable
from withme.data.timeline import OTHER, UNKNOWN
from withme.defaults import DEFAULT_MIN_FRAMES
from withme.errors import InputFileError, WithmeError
from withme.evaluation.frames import code_of, resolve
from withme.geometry.scene import Scene, SceneView, Sphere
from withme.geometry.transforms import Transform
from withme.pipeline.attend import seat_roles
from withme.pipeline.online import HEAD_CENTRE_BEHIND, HEAD_RADIUS, person_name, target_map

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Seconds of pseudo-observations at no offset when a coding is given: a weak prior, so
#: that a target coded for a few frames keeps most of the scene's direction.
SUPERVISED_PRIOR_SECONDS: float = 1.0
#: The tolerances (degrees) tried when a coding is given.
TOLERANCES: tuple[float, ...] = tuple(float(v) for v in range(6, 41))
#: The unsupervised fit has converged when no offset moves more than this, degrees.
CONVERGED: float = 0.01
#: The most iterations of the unsupervised fit.
MAX_ITERATIONS: int = 200


@dataclass
class PersonSamples:
    """One person's frames: times ``t`` (n,) s, the pose table's ``rows`` (n,), the gaze
    of the default eye-head model ``gaze`` (n, 2) pan and tilt (degrees, the person frame),
    and per target of ``names`` (k,) its focus ``codes`` (the study's), direction
    ``target`` (n, k, 2) degrees (pan on the gaze's branch; NaN where absent) and angular
    radius ``radius`` (n, k) degrees; ``poses`` and ``views`` for :func:`focus_codes`."""

    name: str
    t: FloatArray
    rows: IntArray
    gaze: FloatArray
    names: tuple[str, ...]
    codes: tuple[int, ...]
    target: FloatArray
    radius: FloatArray
    poses: list[Transform] = field(default_factory=list)
    views: list[SceneView] = field(default_factory=list)

    @property
    def miss(self) -> FloatArray:
        """(n, k, 2) the gaze minus each target's direction, degrees."""
        return self.gaze[:, None, :] - self.target


@dataclass(frozen=True)
class PersonFit:
    """One person's fitted gaze (:class:`~withme.attention.adaptive.PersonGaze`), per target the
    offset's standard errors (pan, tilt; degrees) and the frames it used (coded frames with
    a coding, else the posterior-weighted count), and the EM iterations (0 with a coding)."""

    gaze: PersonGaze
    offset_sd: Mapping[str, tuple[float, float]]
    frames: Mapping[str, float]
    iterations: int


def person_samples(table: PoseTable, scene: Scene, config: StudyConfig,
                   settings: AttentionSettings | None = None) -> dict[str, PersonSamples]:
    """Every person's samples (see :class:`PersonSamples`): the scene's targets and the
    other people's heads (spheres of ``HEAD_RADIUS`` m, ``HEAD_CENTRE_BEHIND`` m behind the
    sellion) in each frame, named and coded as the online core names them."""
    s = settings or AttentionSettings()
    targets_of = target_map(scene, config)
    roles = seat_roles(table, scene)
    n = len(table)
    t = np.round(table.t, 4)
    base = scene.view(None) if scene.is_static else None
    people = sorted({int(p) for p in table.person.tolist()})
    names_of = {p: person_name(p, roles.get(p)) for p in people}

    def code(name: str) -> int:
        if name in targets_of:
            return code_of(config, targets_of[name]) if targets_of[name] else OTHER
        try:
            meaning = resolve(config, name)
        except KeyError:
            return UNKNOWN  # a person the configuration does not know: not a study target
        return UNKNOWN if meaning is None else code_of(config, meaning)

    frame = table.frame
    starts = (np.flatnonzero(np.concatenate([[True], frame[1:] != frame[:-1]])) if n
              else np.zeros(0, dtype=np.int64))
    ends = np.append(starts[1:], n)
    heads = table.translation - HEAD_CENTRE_BEHIND * table.rotation[:, :, 0]
    out: dict[str, PersonSamples] = {}
    for p in people:
        eyes = EyeHeadModel(s.head_share, s.reference_window, s.up)
        names = (*scene.targets, *(names_of[q] for q in people if q != p))
        k_of = {nm: k for k, nm in enumerate(names)}
        rows, ts, gz, tg, rad, poses, views = [], [], [], [], [], [], []
        for a, b in zip(starts.tolist(), ends.tolist(), strict=True):
            mine = [i for i in range(a, b) if int(table.person[i]) == p]
            if not mine:
                continue
            i = mine[0]
            view = base if base is not None else scene.view(float(t[i]))
            others = [j for j in range(a, b) if int(table.person[j]) != p]
            if others:
                who = [names_of[int(table.person[j])] for j in others]
                view = view.extended(who, who, heads[others], [Sphere(HEAD_RADIUS)] * len(who))
            g = eyes.update(float(t[i]), table.rotation[i], table.translation[i])
            axes = person_frame(g.origin, g.up)
            g_pan, g_tilt = pan_tilt(g.direction, axes).tolist()
            rel = view.positions - g.origin
            ang = pan_tilt(rel, axes)
            dist = np.linalg.norm(rel, axis=1)
            row_t = np.full((len(names), 2), np.nan)
            row_r = np.full(len(names), np.nan)
            for k, nm in enumerate(view.names):
                kk = k_of[nm]
                row_t[kk] = (g_pan - wrap(g_pan - float(ang[k, 0])), ang[k, 1])
                r = bounding_radius(view.shapes[k]) if s.use_size else 0.0
                row_r[kk] = math.degrees(math.asin(min(1.0, r / max(float(dist[k]), 1e-9))))
            rows.append(i)
            ts.append(float(t[i]))
            gz.append((g_pan, g_tilt))
            tg.append(row_t)
            rad.append(row_r)
            poses.append(Transform(table.rotation[i], table.translation[i]))
            views.append(view)
        if rows:
            out[names_of[p]] = PersonSamples(
                names_of[p], np.array(ts), np.array(rows, dtype=np.int64), np.array(gz),
                names, tuple(code(nm) for nm in names), np.array(tg), np.array(rad), poses,
                views)
    return out


def _unit(pan_tilt_deg: FloatArray) -> FloatArray:
    a = np.radians(pan_tilt_deg)
    c = np.cos(a[..., 1])
    return np.stack([c * np.cos(a[..., 0]), c * np.sin(a[..., 0]), np.sin(a[..., 1])], -1)


def _likelihoods(s: PersonSamples, offsets: FloatArray, tolerance: float,
                 unfocused_at: float) -> FloatArray:
    """Per sample, the likelihood of each target (turned by its offset; absent: 0) and of
    *no target*, as :class:`~withme.attention.models.PersonAttention` computes them."""
    where = s.target + offsets[None, :, :]
    where[..., 1] = np.clip(where[..., 1], -89.0, 89.0)
    cos = np.einsum("nkj,nj->nk", _unit(where), _unit(s.gaze))
    centre = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    miss = np.maximum(centre - s.radius, 0.0)
    sigma = tolerance / unfocused_at
    lik = np.exp(-0.5 * (miss / sigma) ** 2)
    lik = np.where(np.isnan(lik), 0.0, lik)
    none = np.full((len(s.t), 1), math.exp(-0.5 * unfocused_at ** 2))
    return np.concatenate([lik, none], axis=1)


def _weights(t: FloatArray) -> FloatArray:
    """Seconds each sample counts for (as the online model: the gap to the previous one,
    at most ``MAX_SAMPLE_WEIGHT``; the first one a fifth of it)."""
    if not t.size:
        return t
    dt = np.diff(t, prepend=t[0] - MAX_SAMPLE_WEIGHT / 5.0)
    return np.minimum(np.maximum(dt, 0.0), MAX_SAMPLE_WEIGHT)


def _offsets(s: PersonSamples, resp: FloatArray, prior_seconds: float
             ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """MAP offsets (k, 2) from posterior weights ``resp`` (n, k + 1), their standard errors
    (k, 2) and the weighted seconds (k,)."""
    miss = np.clip(np.nan_to_num(s.miss), -MAX_OFFSET, MAX_OFFSET)
    w = resp[:, :len(s.names)] * _weights(s.t)[:, None]
    w = np.where(np.isnan(s.target[:, :, 0]), 0.0, w)
    seconds = w.sum(axis=0)
    off = np.einsum("nk,nkj->kj", w, miss) / (seconds + prior_seconds)[:, None]
    frames = np.count_nonzero(resp[:, :len(s.names)] > 0.5, axis=0)
    mean = np.einsum("nk,nkj->kj", w, miss) / np.maximum(seconds, 1e-12)[:, None]
    var = np.einsum("nk,nkj->kj", w, (miss - mean[None]) ** 2) / np.maximum(seconds,
                                                                          1e-12)[:, None]
    sd = np.sqrt(var / np.maximum(frames, 1)[:, None])
    return np.clip(off, -MAX_OFFSET, MAX_OFFSET), sd, seconds


def _gaze(s: PersonSamples, off: FloatArray, seconds: FloatArray, tolerance: float | None
          ) -> PersonGaze:
    keep = [k for k in range(len(s.names)) if seconds[k] > 0]
    return PersonGaze({s.names[k]: (round(float(off[k, 0]), 4), round(float(off[k, 1]), 4))
                       for k in keep},
                      {s.names[k]: max(float(seconds[k]), 1e-3) for k in keep}, tolerance)


def fit_unsupervised(s: PersonSamples, settings: AttentionSettings | None = None,
                     where: str = "", max_iterations: int = MAX_ITERATIONS) -> PersonFit:
    """EM of one person's offsets (see the module); a fit that does not converge in
    ``max_iterations`` is an error naming ``where``."""
    st = settings or AttentionSettings()
    tol = st.tolerance if st.tolerance is not None else st.fov / 2.0
    off = np.zeros((len(s.names), 2))
    for it in range(1, max_iterations + 1):
        resp = forward_backward(s.t, _likelihoods(s, off, tol, st.unfocused_at), st.dwell)
        new, sd, seconds = _offsets(s, resp, DEFAULT_PRIOR_SECONDS)
        moved = float(np.abs(new - off).max()) if off.size else 0.0
        off = new
        if moved < CONVERGED:
            frames = resp[:, :len(s.names)].sum(axis=0)
            return PersonFit(_gaze(s, off, seconds, None),
                             {s.names[k]: (float(sd[k, 0]), float(sd[k, 1]))
                              for k in range(len(s.names)) if seconds[k] > 0},
                             {s.names[k]: float(frames[k]) for k in range(len(s.names))
                              if seconds[k] > 0}, it)
    raise WithmeError(f"{where}person {s.name}: the unsupervised fit did not converge in "
                      f"{max_iterations} iteration{'s' if max_iterations != 1 else ''} (the gaze "
                      "shows no clusters near the "
                      "scene's targets); check the scene with 'withme scene check', or fit "
                      "on a coding (--coding)")


def coded_responsibilities(s: PersonSamples, coded: FloatArray) -> FloatArray:
    """One-hot weights of the coded targets (rows: samples; ``coded`` the focus code per
    sample, ``UNKNOWN`` = not coded, ``OTHER`` = no target): of several targets of the
    coded code, the one nearest the gaze."""
    n, k = len(s.t), len(s.names)
    resp = np.zeros((n, k + 1))
    codes = np.array(s.codes)
    for i in np.flatnonzero(coded != UNKNOWN).tolist():
        c = int(coded[i])
        if c == OTHER:
            resp[i, k] = 1.0
            continue
        hit = np.flatnonzero((codes == c) & np.isfinite(s.target[i, :, 0]))
        if hit.size == 0:
            continue
        if hit.size > 1:
            hit = hit[[int(np.argmin(np.abs(s.miss[i, hit, 0])))]]
        resp[i, hit[0]] = 1.0
    return resp


def fit_supervised(s: PersonSamples, coded: FloatArray, settings: AttentionSettings | None,
                   where: str, min_frames: int = DEFAULT_MIN_FRAMES,
                   target_names: Sequence[str] = (), min_other_frames: int | None = None
                   ) -> PersonFit:
    """One person's offsets from coded samples (``coded``: a focus code per sample,
    ``UNKNOWN`` = not coded), then the tolerance of best agreement on them (see the
    module). A coded target with fewer than ``min_frames`` frames is an error; the
    tolerance is fitted when ``min_other_frames`` (default ``min_frames``) frames are coded
    on no target."""
    st = settings or AttentionSettings()
    resp = coded_responsibilities(s, coded)
    frames = resp[:, :len(s.names)].sum(axis=0)
    by_code: dict[int, float] = {}
    for k, c in enumerate(s.codes):
        by_code[c] = by_code.get(c, 0.0) + float(frames[k])
    few = sorted(c for c, v in by_code.items() if 0 < v < min_frames)
    if few:
        def label(c: int) -> str:
            return "|".join(nm for b, nm in enumerate(target_names) if c >> b & 1) or str(c)

        raise InputFileError(
            f"{where}person {s.name}: too few coded frames for "
            + ", ".join(f"{label(c)} ({int(by_code[c])})" for c in few)
            + f" (at least {min_frames} each): code more of the session, lower --min-frames, "
            "or fit without --coding"
        )
    if not frames.any():
        raise InputFileError(f"{where}person {s.name}: no coded frame on a target of the scene")
    off, sd, seconds = _offsets(s, resp, SUPERVISED_PRIOR_SECONDS)
    mask = coded != UNKNOWN
    codes = np.array([*s.codes, OTHER])
    used = [k for k in range(len(s.names)) if seconds[k] > 0]
    offset_sd = {s.names[k]: (float(sd[k, 0]), float(sd[k, 1])) for k in used}
    counts = {s.names[k]: float(frames[k]) for k in used}
    if int(np.count_nonzero(coded == OTHER)) < (
            min_frames if min_other_frames is None else min_other_frames):
        # without looks at no target the coding says nothing of where a look at a target
        # ends: the tolerance stays the model's
        return PersonFit(_gaze(s, off, seconds, None), offset_sd, counts, 0)
    best_tol, best = TOLERANCES[0], -1.0
    for tol in TOLERANCES:
        post = forward(s.t, _likelihoods(s, off, tol, st.unfocused_at), st.dwell)
        agree = float(np.mean(codes[np.argmax(post, axis=1)][mask] == coded[mask]))
        if agree > best + 1e-12:
            best_tol, best = tol, agree
    return PersonFit(_gaze(s, off, seconds, best_tol), offset_sd, counts, 0)


def focus_codes(s: PersonSamples, gaze: PersonGaze | None,
                settings: AttentionSettings) -> IntArray:
    """The focus code of every sample under the model of ``settings`` (through
    :class:`~withme.attention.models.PersonAttention`, as the online core runs it), with
    ``gaze`` as the person's fitted gaze (``None``: none)."""
    st = settings if gaze is None else replace(settings, people={s.name: gaze})
    model = PersonAttention(st, s.name)
    out = np.empty(len(s.t), dtype=np.int64)
    code_of_name = dict(zip(s.names, s.codes, strict=True))
    for i, (t, pose, view) in enumerate(zip(s.t.tolist(), s.poses, s.views, strict=True)):
        est = model.update(t, pose, view)
        assert est.focus is not None
        out[i] = code_of_name.get(est.focus.targets[0], OTHER) if est.focus.targets else OTHER
    return out


def coded_codes(samples: Mapping[str, PersonSamples], coding: object, config: StudyConfig,
                tolerance: float = 0.0005, fit_until: float | None = None
                ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Per person of ``samples`` that ``coding`` (:class:`withme.io.coding.Coding`) codes:
    the focus code of every sample (``UNKNOWN`` where not coded) for the fit (coded before
    ``fit_until`` s, all when ``None``) and for the rest (held out). Every problem at once:
    unknown labels, coded targets the scene does not have, coded people without poses, a
    coding that meets no pose row."""
    from withme.errors import InputFileError, collect
    from withme.evaluation.frames import match_times

    problems: list[str] = []
    persons = sorted(samples)
    src = getattr(coding, "source", "<coding>")
    out: dict[str, tuple[FloatArray, FloatArray]] = {}
    frames = getattr(coding, "frames", {})
    intervals = getattr(coding, "intervals", {})
    matched = 0
    for coded in sorted({*frames, *intervals}):
        who = next((n for n in (coded, f"person_{coded}") if n in samples), None)
        if who is None:
            problems.append(f"{src}: person {coded!r} has no head poses (people: "
                            f"{', '.join(persons)})")
            continue
        s = samples[who]
        code = np.full(len(s.t), float(UNKNOWN))
        present = {c for c in s.codes if c not in (UNKNOWN, OTHER)}
        items: list[tuple[int, str, str]] = []  # sample index, label, where
        if coded in frames:
            rows = frames[coded]
            idx = match_times([t for t, _, _ in rows], s.t, tolerance)
            for (_, label, where), k in zip(rows, idx.tolist(), strict=True):
                if k >= 0:
                    items.append((k, label, where))
        for a, b, label, where in intervals.get(coded, []):
            for k in np.flatnonzero((s.t >= a) & (s.t < b)).tolist():
                items.append((k, label, where))
        for k, label, where in items:
            try:
                c = code_of(config, label.split("|") if label else [])
            except KeyError:
                problems.append(f"{where}: unknown label {label!r} (configuration "
                                f"{config.source})")
                continue
            if c not in (OTHER, UNKNOWN) and c not in present:
                problems.append(f"{where}: {label!r} is coded, but the scene has no target "
                                f"that stands for it (targets seen by {who}: "
                                f"{', '.join(s.names)}); add it to the scene")
                continue
            code[k] = c
        if len(problems) > 20:
            break
        matched += int(np.count_nonzero(code != UNKNOWN))
        train = code.copy()
        rest = np.full(len(s.t), float(UNKNOWN))
        if fit_until is not None:
            late = s.t >= fit_until
            rest[late] = code[late]
            train[late] = UNKNOWN
        out[who] = (train, rest)
    if problems:
        raise collect(sorted(set(problems))[:20], f"Coding {src}", kind=InputFileError)
    if matched == 0:
        span = ", ".join(f"{n} {s.t[0]:.2f}-{s.t[-1]:.2f} s" for n, s in samples.items()
                         if len(s.t))
        raise InputFileError(
            f"{src}: no coded frame meets a head pose (the poses span {span}; "
            f"frame times must match within {tolerance} s): is it the coding "
            "of this recording?"
        )
    if fit_until is not None and not any((tr != UNKNOWN).any() for tr, _ in out.values()):
        raise InputFileError(f"{src}: nothing is coded before --fit-until {fit_until} s.")
    return out
