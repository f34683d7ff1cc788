"""Focus and with-me-ness from a table of head poses computed elsewhere (``withme attend``).

The same rules as the online core (:mod:`withme.pipeline.online`): the scene's targets and the other
people's heads (a sphere of :data:`~withme.pipeline.online.HEAD_RADIUS` m centred
:data:`~withme.pipeline.online.HEAD_CENTRE_BEHIND` m behind each head's origin) in each person's
cone, nobody their own target, seats giving roles (once, to the first person whose head is
in the seat, in time order), one W per person. The persons are the table's own ids. It is
computed for all rows at once with numpy (the cone test of every row and target as arrays;
the exact box test only for rows whose cone meets a box's bounding sphere but not its
centre), and W from the offline series that the online W equals tick for tick
(:func:`~withme.withmeness.hard.trailing_withmeness` over
:meth:`~withme.data.timeline.FocusTimeline.from_samples`).

Rows: one per pose row (per frame and person), plus, as in ``withme track``, an unknown
row for each person already seen who has no row in a frame of the table. A frame without
any face has no row in a pose table, so it cannot be told from no frame: there the last
focus holds for up to :data:`~withme.data.timeline.MAX_HOLD` s, where ``withme track`` would
log unknown (the focus of every row is the same; W can differ there).

``occlusion=True`` uses the online core's per-row test (slower). The ``eyehead`` and
``probabilistic`` models (:mod:`withme.attention.models`: a state per person, the gaze
reference and the focus filter) are computed per person over time: the gaze and the angles
of every row to every target as arrays, the running reference, the forward filter and the
expected W as short plain-float loops with the online core's arithmetic, so that the
focus, probabilities, W and expected W equal those of the online core (``withme track`` on
the same poses) to the last bit. With a phase prior (``prior_weight != 1``) or the eyes
(``eyes=True``) the rows go through the online core itself, frame by frame.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from withme.attention.cone import AttentionField
from withme.attention.eyehead import gaze_rows
from withme.attention.models import (
    NO_TARGET,
    AttentionSettings,
    PersonAttention,
    bounding_radius,
    with_scene_gaze,
)
from withme.attention.probabilistic import float_sum
from withme.data.cells import person_key
from withme.data.config import StudyConfig
from withme.data.poses import PoseTable
from withme.defaults import DEFAULT_FOV, MAX_HOLD
from withme.errors import WithmeError, WithmeWarning
from withme.geometry.scene import Box, Scene, SceneView, Sphere
from withme.pipeline.online import (
    HEAD_CENTRE_BEHIND,
    HEAD_RADIUS,
    OnlineCore,
    attention_settings,
    default_config,
    person_name,
    target_map,
)
from withme.withmeness.expected import OnlineExpectedWithmeness

if TYPE_CHECKING:
    from withme.io.sessiontables import SessionTables
from withme.data.timeline import FocusTimeline, PhaseTimeline
from withme.withmeness.hard import trailing_withmeness

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class AttendResult:
    """The rows of ``focus.csv`` and ``withmeness.csv``: ``t`` (s), ``person`` (id),
    ``name`` (the role from the row where the person's head first sat in its seat, else
    ``person_<id>``), ``targets`` (``None`` = unknown) and ``phase``, ``w`` (NaN =
    undefined) per row, in time order (per frame: the table's rows, then the unknown rows
    by id); ``probabilities`` per row from the probabilistic model, and ``w_expected`` its
    expected W (NaN = undefined; both ``None``: another model). :attr:`keys` and
    :attr:`roles` are the ``person`` and ``role`` cells of the tables."""

    t: FloatArray
    person: NDArray[np.int64]
    names: list[str]
    targets: list[tuple[str, ...] | None]
    phases: list[str | None]
    w: FloatArray
    probabilities: list[Mapping[str, float] | None] | None = None
    w_expected: FloatArray | None = None

    def __len__(self) -> int:
        return int(self.t.size)

    @property
    def keys(self) -> list[str]:
        """The person key of each row, ``person_<id>`` (with or without a role)."""
        return [person_key(p) for p in self.person.tolist()]

    @property
    def roles(self) -> list[str | None]:
        """The role of each row (``None``: none yet, or none)."""
        return [None if name == key else name
                for name, key in zip(self.names, self.keys, strict=True)]

    def tables(self) -> SessionTables:
        """The rows as DataFrames, as :func:`withme.read_session` gives a folder's."""
        from withme.io.sessiontables import tables_of_attend

        return tables_of_attend(self)


def _cone(
    field: AttentionField, face: FloatArray, radius: FloatArray
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], FloatArray]:
    """(in cone by origin or sphere, bounding sphere met, angle in degrees) of points
    ``face`` (n, m, 3) in the face frames, with radii (m,) (0 = a point)."""
    x, y, z = face[..., 0], face[..., 1], face[..., 2]
    radial = np.hypot(y, z)
    inside = radial < field.tan_half * x
    angle = np.arctan2(radial, x)
    sized = (radius > 0) & field.use_size
    d = np.sqrt(x * x + radial * radial)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.minimum(np.where(d > 0, radius / np.maximum(d, 1e-300), np.inf), 1.0)
    meets = sized & ((d <= radius) | (angle < field.half_angle + np.arcsin(ratio)))
    return inside, meets, np.degrees(angle)


def attend(
    table: PoseTable,
    scene: Scene,
    config: StudyConfig | None = None,
    phases: Sequence[tuple[float, float, str]] = (),
    *,
    fov: float = DEFAULT_FOV,
    use_size: bool = True,
    occlusion: bool = False,
    window: float | None = None,
    max_hold: float = MAX_HOLD,
    attention: str | AttentionSettings | None = None,
) -> AttendResult:
    """Focus and W of every row of ``table`` in ``scene`` (see the module docstring).

    ``phases``: ``(start, end, phase)`` intervals in seconds; ``fov`` degrees; ``window``
    seconds (default: the configuration's); ``attention``: the attention model (a name or
    settings; ``None``: the default model, ``probabilistic``).
    """
    settings = with_scene_gaze(attention_settings(attention, fov, use_size, occlusion), scene)
    if len(table):  # Unix-epoch times would make a grid of 10^10 ticks: refused first
        from withme.io.files import check_grid

        tick = (default_config(scene) if config is None else config).tick
        last = float(np.nanmax(table.t))
        if math.isfinite(last):
            check_grid(math.floor(last / tick + 1e-6) + 1, tick, table.source)
    if settings.spec.gaze:
        return _attend_models(table, scene, config, phases, settings, window, max_hold)
    config = default_config(scene) if config is None else config
    targets_of = target_map(scene, config)
    field = AttentionField(fov, use_size, occlusion)
    n = len(table)
    t = np.round(table.t, 4)
    rot, pos = table.rotation, table.translation
    roles = seat_roles(table, scene)
    names_of = {int(p): person_name(int(p), roles.get(int(p))) for p in np.unique(table.person)}
    # -- the scene's targets ------------------------------------------------------------
    static = scene.is_static
    view = scene.view(None if static else float(t[0]) if n else None)
    m = len(view)
    # hits as flat arrays: row, angle (degrees), tie order, name code (k < m: scene target k;
    # m + j: the person of row j)
    rows_hit: list[np.ndarray] = []
    angles_hit: list[np.ndarray] = []
    codes_hit: list[np.ndarray] = []
    if occlusion:
        r_, a_, c_ = _occluding(field, table, scene, t, m)
        rows_hit.append(r_)
        angles_hit.append(a_)
        codes_hit.append(c_)
    elif n and m:
        if static:
            centres = np.broadcast_to(view.positions, (n, m, 3))
        else:
            centres = np.stack([scene.view(float(ti)).positions for ti in t])
        d = centres - pos[:, None, :]
        face = np.einsum("nki,nmk->nmi", rot, d)  # R^T (p - t)
        radius = np.array([s.radius if isinstance(s, Sphere) else
                           float(np.linalg.norm(s.half)) if isinstance(s, Box) else 0.0
                           for s in view.shapes])
        inside, meets, angle = _cone(field, face, radius)
        is_box = np.array([isinstance(s, Box) for s in view.shapes])
        hit = inside | (meets & ~is_box)
        ii, kk = np.nonzero(meets & is_box & ~inside)
        if ii.size:
            halves = np.array([s.half if isinstance(s, Box) else np.zeros(3)
                               for s in view.shapes])
            if static:
                box_rot = view.rotations[kk]
            else:
                box_rot = np.array([scene.view(float(t[i])).rotations[k]
                                    for i, k in zip(ii, kk, strict=True)])
            hit[ii, kk] = field.meets_boxes(face[ii, kk], rot[ii], box_rot, halves[kk])
        ii, kk = np.nonzero(hit)
        rows_hit.append(ii)
        angles_hit.append(angle[ii, kk])
        codes_hit.append(kk)
    # -- the other people -------------------------------------------------------------
    if not occlusion and n > 1:
        heads = pos - HEAD_CENTRE_BEHIND * rot[:, :, 0]
        r_head = np.array([HEAD_RADIUS])
        frame = table.frame
        for off in range(1, n):
            same = np.flatnonzero(frame[:-off] == frame[off:])
            if same.size == 0:
                break
            for a, b in ((same, same + off), (same + off, same)):
                rel = np.einsum("nki,nk->ni", rot[a], heads[b] - pos[a])[:, None, :]
                inside, meets, angle = _cone(field, rel, r_head)
                ok = (inside | meets)[:, 0]
                rows_hit.append(a[ok])
                angles_hit.append(angle[ok, 0])
                codes_hit.append(m + b[ok])
    person_names = sorted(set(names_of.values()))
    name_index = {name: k for k, name in enumerate(person_names)}
    row_name = np.array([name_index[names_of[int(p)]] for p in table.person], dtype=np.int64)
    row_targets = _cells(n, rows_hit, angles_hit, codes_hit, view.names, targets_of,
                         row_name, person_names)
    return _with_unknown_rows_and_w(table, t, row_targets, names_of, config, phases, window,
                                    max_hold)


def seat_roles(table: PoseTable, scene: Scene) -> dict[int, str]:
    """Person id -> the role of the seat their head is first seen in (sticky, first come
    first served, in time order), as the online core assigns them."""
    roles: dict[int, str] = {}
    if not scene.seats:
        return roles
    held: set[str] = set()
    t = np.round(table.t, 4)
    for i in range(len(table)):
        pid = int(table.person[i])
        if pid in roles:
            continue
        role = scene.seat_at(table.translation[i], float(t[i]))
        if role is not None and role not in held:
            roles[pid] = role
            held.add(role)
    return roles


def _cells(
    n: int,
    rows_hit: list[np.ndarray],
    angles_hit: list[np.ndarray],
    codes_hit: list[np.ndarray],
    scene_names: Sequence[str],
    targets_of: dict[str, tuple[str, ...]],
    row_name: NDArray[np.int64],
    person_names: list[str],
) -> list[tuple[str, ...]]:
    """The names logged per row: hits sorted by angle (then the view's order), each mapped
    to the study targets it stands for, without repeats. A hit code ``k < m`` is scene
    target ``k``, ``m + j`` the person of row ``j``."""
    if not rows_hit or sum(r.size for r in rows_hit) == 0:
        return [()] * n
    m = len(scene_names)
    rows = np.concatenate(rows_hit)
    angles = np.concatenate(angles_hit)
    codes = np.concatenate(codes_hit).astype(np.int64)
    order = np.lexsort((codes, angles, rows))
    rows, codes = rows[order], codes[order]
    is_person = codes >= m
    codes[is_person] = m + row_name[codes[is_person] - m]  # the person's name, not the row
    starts = np.searchsorted(rows, np.arange(n), side="left").tolist()
    ends = np.searchsorted(rows, np.arange(n), side="right").tolist()
    code_list = codes.tolist()
    names = [targets_of[nm] for nm in scene_names]
    names += [targets_of.get(nm, (nm,)) for nm in person_names]
    cache: dict[tuple[int, ...], tuple[str, ...]] = {}
    out: list[tuple[str, ...]] = []
    for i in range(n):
        s0, s1 = starts[i], ends[i]
        if s0 == s1:
            out.append(())
            continue
        key = tuple(code_list[s0:s1])
        cell = cache.get(key)
        if cell is None:
            cell = cache[key] = tuple(dict.fromkeys(x for c in key for x in names[c]))
        out.append(cell)
    return out


def _attend_online(
    table: PoseTable,
    scene: Scene,
    config: StudyConfig | None,
    phases: Sequence[tuple[float, float, str]],
    settings: AttentionSettings,
    window: float | None,
    max_hold: float,
) -> AttendResult:
    """The rows through :class:`~withme.pipeline.online.OnlineCore`, frame by frame (the table's
    ids)."""
    from withme.data.phases import PhaseFeed

    core = OnlineCore(scene, config, appearance=None, window=window, max_hold=max_hold,
                      phases=PhaseFeed.from_intervals(list(phases)), attention=settings)
    out_t: list[float] = []
    out_p: list[int] = []
    names: list[str] = []
    targets: list[tuple[str, ...] | None] = []
    row_phases: list[str | None] = []
    w: list[float] = []
    w_expected: list[float] = []
    probs: list[Mapping[str, float] | None] = []
    n = len(table)
    start = 0
    while start < n:
        end = start
        while end < n and table.frame[end] == table.frame[start]:
            end += 1
        poses = [_Pose(table.rotation[i], table.translation[i]) for i in range(start, end)]
        ids = [int(table.person[i]) for i in range(start, end)]
        frame = core.step(poses, float(table.t[start]), int(table.frame[start]), ids=ids)
        for person in frame.persons:
            out_t.append(frame.t)
            out_p.append(person.person)
            names.append(person.name)
            targets.append(person.targets)
            row_phases.append(person.update.phase)
            w.append(person.update.w)
            w_expected.append(math.nan if person.expected is None else person.expected.w)
            probs.append(person.probabilities)
        start = end
    return AttendResult(np.asarray(out_t, dtype=np.float64), np.asarray(out_p, dtype=np.int64),
                        names, targets, row_phases, np.asarray(w, dtype=np.float64), probs,
                        np.asarray(w_expected, dtype=np.float64)
                        if settings.spec.filtered else None)


def _occluding(
    field: AttentionField, table: PoseTable, scene: Scene, t: FloatArray, m: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The per-row test of the online core (with occlusion): every target and person, as
    (row, angle, name code) arrays (see :func:`attend`)."""
    head = Sphere(HEAD_RADIUS)
    rot, pos = table.rotation, table.translation
    rows: list[int] = []
    angles: list[float] = []
    codes: list[int] = []
    start = 0
    n = len(table)
    while start < n:
        end = start
        while end < n and table.frame[end] == table.frame[start]:
            end += 1
        base = scene.view(float(t[start]))
        members = list(range(start, end))
        centres = np.array([pos[j] - HEAD_CENTRE_BEHIND * rot[j][:, 0] for j in members])
        names = [f"#{j}" for j in members]
        view: SceneView = base.extended(names, names, centres, [head] * len(members))
        for k, i in enumerate(members):
            focus = field.focus(_Pose(rot[i], pos[i]), view, skip=m + k)
            assert focus is not None
            for name, angle in zip(focus.targets, focus.angles, strict=True):
                code = int(name[1:]) + m if name.startswith("#") and name not in scene.frames \
                    else base.names.index(name)
                rows.append(i)
                angles.append(float(angle))
                codes.append(code)
        start = end
    return (np.asarray(rows, dtype=np.int64), np.asarray(angles, dtype=np.float64),
            np.asarray(codes, dtype=np.int64))


@dataclass(frozen=True)
class _Pose:
    rotation: FloatArray
    translation: FloatArray


def _with_unknown_rows_and_w(
    table: PoseTable,
    t: FloatArray,
    row_targets: list[tuple[str, ...]],
    names_of: dict[int, str],
    config: StudyConfig,
    phases: Sequence[tuple[float, float, str]],
    window: float | None,
    max_hold: float,
) -> AttendResult:
    """Add the unknown rows of persons seen before but absent from a frame; W per row."""
    n = len(table)
    if n == 0:
        return AttendResult(np.zeros(0), np.zeros(0, dtype=np.int64), [], [], [], np.zeros(0))
    new_frame = np.concatenate([[True], table.frame[1:] != table.frame[:-1]])
    fi = np.cumsum(new_frame) - 1  # frame index of each row
    frame_t = t[new_frame]
    ids, pi = np.unique(table.person, return_inverse=True)
    n_frames, n_people = int(fi[-1]) + 1, ids.size
    present = np.zeros((n_frames, n_people), dtype=bool)
    present[fi, pi] = True
    first = np.argmax(present, axis=0)
    seen = np.arange(n_frames)[:, None] >= first[None, :]
    uf, up = np.nonzero(seen & ~present)  # (frame, person) of the unknown rows
    out_frame = np.concatenate([fi, uf])
    out_kind = np.concatenate([np.zeros(n, dtype=np.int64), np.ones(uf.size, dtype=np.int64)])
    out_sub = np.concatenate([np.arange(n), up])
    order = np.lexsort((out_sub, out_kind, out_frame))
    is_row = out_kind[order] == 0
    src = out_sub[order]
    times = np.where(is_row, t[np.where(is_row, src, 0)], frame_t[out_frame[order]])
    persons = np.where(is_row, table.person[np.where(is_row, src, 0)], ids[np.where(is_row, 0,
                                                                                      src)])
    out_p = persons.tolist()
    out_targets: list[tuple[str, ...] | None] = [
        row_targets[k] if r else None for k, r in zip(src.tolist(), is_row.tolist(),
                                                      strict=True)]
    seen_ids = ids[np.argsort(first, kind="stable")].tolist()
    dt = config.tick
    w = np.full(times.size, math.nan)
    row_phase: list[str | None] = [None] * times.size
    if times.size:
        n_ticks = math.floor(times[-1] / dt + 1e-6) + 1
        names = list(config.phases)
        for _, _, p in phases:
            if p not in names:
                names.append(p)
        timeline = PhaseTimeline.from_intervals(list(phases), n_ticks, dt, phases=names)
        expected = timeline.expected(config.phases, config.targets)
        index = {name: k for k, name in enumerate(config.targets)}
        code_of: dict[tuple[str, ...] | None, int] = {None: -1}
        for tg in out_targets:
            if tg is not None and tg not in code_of:
                code_of[tg] = sum(1 << index[x] for x in tg if x in index)
        codes = np.array([code_of[tg] for tg in out_targets], dtype=np.int64)
        window_ticks = round((config.window if window is None else window) / dt)
        tick_now = np.floor(times / dt + 1e-6).astype(np.int64)
        for pid in seen_ids:
            rows = np.flatnonzero(persons == pid)
            focus = FocusTimeline.from_samples(times[rows], codes[rows], config.targets,
                                               n_ticks, dt, 0.0, max_hold)
            series = trailing_withmeness(focus.codes, expected, window_ticks, dt=dt)
            w[rows] = series[tick_now[rows]]
        phase_codes = timeline.codes[np.clip(tick_now, 0, n_ticks - 1)]
        # the phase of a row: the phase of the tick at its time (as the online W reports)
        row_phase = [None if c < 0 else timeline.phases[c] for c in phase_codes.tolist()]
    return AttendResult(times, persons, [names_of[p] for p in out_p], out_targets,
                        row_phase, w)


def _attend_models(
    table: PoseTable,
    scene: Scene,
    config: StudyConfig | None,
    phases: Sequence[tuple[float, float, str]],
    settings: AttentionSettings,
    window: float | None,
    max_hold: float,
) -> AttendResult:
    """The ``eyehead`` and ``probabilistic`` models over the whole table: the numbers of
    :func:`_attend_online` (the online core's), computed per person over time. The gaze and
    the angles of every row to every target (the scene's and the other people's heads) are
    arrays; the running reference and the focus filter's forward recursion are short loops
    per person; W as for the paper's model, the expected W by the online accumulator."""
    n = len(table)
    frame = table.frame
    new_frame = np.concatenate([[True], frame[1:] != frame[:-1]]) if n else np.zeros(0, bool)
    starts = np.flatnonzero(new_frame)
    ends = np.append(starts[1:], n)
    frame_t = [round(float(table.t[s]), 4) for s in starts.tolist()]  # as OnlineCore.step
    ordered = all(math.isfinite(x) for x in frame_t) and all(
        b >= a for a, b in itertools.pairwise(frame_t))
    pid = table.person.astype(np.int64)
    fi = np.cumsum(new_frame) - 1
    unique_ids = not n or np.unique(fi * (int(pid.max()) - int(pid.min()) + 1)
                                    + (pid - pid.min())).size == n
    if (not n or not ordered or not unique_ids or settings.prior_weight != 1.0
            or settings.eyes or scene.has_pushed_poses or settings.spec.learns
            or not settings.spec.is_person_attention or settings.people):
        # the core's own errors (time order), the phase prior, the eyes (the iris points of a
        # pose, which a pose table does not carry), a model that learns (each sample
        # changes the next one's gaze), a model of its own (arithmetic unknown here) and
        # fitted lines per person: frame by frame
        return _attend_online(table, scene, config, phases, settings, window, max_hold)
    config = default_config(scene) if config is None else config
    targets_of = target_map(scene, config)
    probabilistic = settings.spec.filtered
    rot, pos = table.rotation, table.translation
    row_t = np.asarray(frame_t, dtype=np.float64)[fi]
    n_frames = starts.size
    size = ends - starts
    k_in_frame = np.arange(n) - starts[fi]
    pid_list = pid.tolist()
    # -- names: roles from seats, sticky, in time order (as OnlineCore._view) ------------
    roles: dict[int, str] = {}
    role_frame: dict[int, int] = {}
    if scene.seats:
        held: set[str] = set()
        fi_list = fi.tolist()
        for i in range(n):
            p = pid_list[i]
            if p in roles:
                continue
            role = scene.seat_at(pos[i], float(row_t[i]))
            if role is not None and role not in held:
                roles[p] = role
                role_frame[p] = fi_list[i]
                held.add(role)
        row_names = [person_name(p, roles[p]) if p in roles and role_frame[p] <= f
                     else person_name(p) for p, f in zip(pid_list, fi_list, strict=True)]
    else:
        plain = {p: person_name(p) for p in set(pid_list)}
        row_names = [plain[p] for p in pid_list]
    # -- the targets of every row: the scene's, then the heads of the frame's rows --------
    static = not scene.has_trajectories
    base = scene.view(None if static else frame_t[0])
    m = len(base)
    k_max = int(size.max())
    slots = m + k_max
    if static:
        centres = np.empty((n, slots, 3))
        centres[:, :m] = base.positions
    else:
        centres = np.empty((n, slots, 3))
        per_frame = np.stack([scene.view(x).positions for x in frame_t]).reshape(n_frames, m, 3)
        centres[:, :m] = per_frame[fi]
    heads = pos - HEAD_CENTRE_BEHIND * rot[:, :, 0]  # as OnlineCore._view
    j = np.arange(k_max)
    head_row = starts[fi][:, None] + j[None, :]  # the frame's row in slot m + j
    present = j[None, :] < size[fi][:, None]
    head_row = np.where(present, head_row, 0)
    centres[:, m:] = heads[head_row]
    valid = np.ones((n, slots), dtype=bool)
    valid[:, m:] = present & (j[None, :] != k_in_frame[:, None])
    radii = np.empty(slots)
    radii[:m] = [bounding_radius(s) if settings.use_size else 0.0 for s in base.shapes]
    radii[m:] = HEAD_RADIUS if settings.use_size else 0.0
    scene_tol = [settings.tolerance_of(nm, lab)
                 for nm, lab in zip(base.names, base.labels, strict=True)]
    tol = np.empty((n, slots))
    tol[:, :m] = scene_tol
    name_tol = {nm: settings.tolerance_of(nm, nm) for nm in set(row_names)}
    row_tol = np.array([name_tol[nm] for nm in row_names])
    tol[:, m:] = row_tol[head_row]
    # -- the gaze of every row, per person over time --------------------------------------
    model = PersonAttention(settings)
    origin = np.empty((n, 3))
    direction = np.empty((n, 3))
    person_rows = {p: np.flatnonzero(pid == p) for p in np.unique(pid).tolist()}
    for rows in person_rows.values():
        origin[rows], direction[rows] = gaze_rows(model.eye_head, row_t[rows], rot[rows],
                                                  pos[rows])
    # -- the angles of every row to every target (as gazemodel.angles_rad) ----------------
    p_rel = centres - origin[:, None, :]
    d = np.sqrt(np.einsum("rij,rij->ri", p_rel, p_rel))
    inv = 1.0 / np.maximum(d, 1e-12)
    cos = np.matmul(p_rel, direction[:, :, None])[..., 0]
    centre = np.arccos(np.minimum(np.maximum(cos * inv, -1.0), 1.0))
    ratio = radii * inv
    miss = np.maximum(centre - np.arcsin(np.minimum(ratio, 1.0)), 0.0) * (ratio < 1.0)
    person_names = sorted(set(row_names))
    name_index = {name: k for k, name in enumerate(person_names)}
    row_name = np.array([name_index[nm] for nm in row_names], dtype=np.int64)
    probs_of_row: list[Mapping[str, float] | None] = [None] * n
    vectors: list[_Vector | None] = []
    changes, after = _phase_changes(config, phases, frame_t)
    if not probabilistic:
        hit = valid & (miss < np.radians(tol))
        ii, kk = np.nonzero(hit)
        codes = np.where(kk < m, kk, m + head_row[ii, np.maximum(kk - m, 0)])
        row_targets = _cells(n, [ii], [centre[ii, kk]], [codes], base.names, targets_of,
                             row_name, person_names)
    else:
        z = miss * (settings.unfocused_at / np.radians(tol))
        lik = np.exp(-0.5 * z * z)
        row_targets, probs_of_row, vectors = _filter_rows(
            settings, config, targets_of, base.names, row_names, lik, valid, k_in_frame,
            person_rows, fi, starts, ends, frame_t)
    names_of = {p: person_name(p, roles.get(p)) for p in person_rows}
    result = _with_unknown_rows_and_w(table, row_t, row_targets, names_of, config, phases,
                                      window, max_hold)
    out_rows, out_frames = _layout(table)
    # the name at the time of each row (a role starts when the head first sits in its seat)
    out_names = [row_names[r] if r >= 0 else
                 person_name(p, roles[p]) if p in roles and role_frame[p] <= f
                 else person_name(p)
                 for r, f, p in zip(out_rows.tolist(), out_frames.tolist(),
                                    result.person.tolist(), strict=True)]
    probabilities = [probs_of_row[r] if r >= 0 else None for r in out_rows.tolist()]
    w_expected = None
    if probabilistic:
        w_expected = _expected_w(out_rows, out_frames, result.person, vectors, config,
                                 changes, after, frame_t, window, max_hold)
    return AttendResult(result.t, result.person, out_names, result.targets, result.phases,
                        result.w, probabilities, w_expected)


def _layout(table: PoseTable) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The output rows of :func:`_with_unknown_rows_and_w`, in its order: the table's row
    of each (-1: an unknown row) and its frame index (0 = the table's first frame)."""
    n = len(table)
    new_frame = np.concatenate([[True], table.frame[1:] != table.frame[:-1]])
    fi = np.cumsum(new_frame) - 1
    _, pi = np.unique(table.person, return_inverse=True)
    n_frames, n_people = int(fi[-1]) + 1, int(pi.max()) + 1
    present = np.zeros((n_frames, n_people), dtype=bool)
    present[fi, pi] = True
    first = np.argmax(present, axis=0)
    seen = np.arange(n_frames)[:, None] >= first[None, :]
    uf, up = np.nonzero(seen & ~present)
    out_frame = np.concatenate([fi, uf])
    out_kind = np.concatenate([np.zeros(n, dtype=np.int64), np.ones(uf.size, dtype=np.int64)])
    out_sub = np.concatenate([np.arange(n), up])
    order = np.lexsort((out_sub, out_kind, out_frame))
    rows = np.where(out_kind[order] == 0, out_sub[order], -1)
    return rows.astype(np.int64), out_frame[order].astype(np.int64)


def _phase_changes(
    config: StudyConfig, phases: Sequence[tuple[float, float, str]], frame_t: list[float]
) -> tuple[list[list[tuple[float, str | None]]], list[tuple[str | None, float]]]:
    """Per frame, the phase changes the online core applies before it (``(asked, phase)``,
    as ``OnlineCore._apply_phases``), and the phase and its start after them."""
    from withme.data.phases import PhaseFeed

    feed = PhaseFeed.from_intervals(list(phases))
    last_t = -math.inf
    phase: str | None = None
    asked_at = 0.0
    unknown: set[str] = set()
    changes: list[list[tuple[float, str | None]]] = []
    after: list[tuple[str | None, float]] = []
    for t in frame_t:
        now: list[tuple[float, str | None]] = []
        # (feed.due(t) when a change is due: the feed holds timed changes only)
        due = feed.next_time <= t
        for when, new in feed.due(t) if due else ():
            if new is not None and new not in config.phases and new not in unknown:
                unknown.add(new)
                from withme.io.files import shorten

                warnings.warn(f"phase {shorten(new)} is not in the configuration: no target is "
                              f"expected", WithmeWarning, stacklevel=4)
            asked = max(when, last_t)
            now.append((asked, new))
            phase, asked_at = new, asked
        last_t = t
        changes.append(now)
        after.append((phase, asked_at))
    return changes, after


def _filter_rows(
    settings: AttentionSettings,
    config: StudyConfig,
    targets_of: dict[str, tuple[str, ...]],
    scene_names: tuple[str, ...],
    row_names: list[str],
    lik: FloatArray,
    valid: NDArray[np.bool_],
    k_in_frame: NDArray[np.int64],
    person_rows: dict[int, NDArray[np.int64]],
    fi: NDArray[np.int64],
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    frame_t: list[float],
) -> tuple[list[tuple[str, ...]], list[Mapping[str, float] | None], list[_Vector | None]]:
    """The probabilistic model's forward filter per person over its frames: the numbers of
    :class:`~withme.attention.probabilistic.FocusFilter` inside
    :meth:`~withme.attention.models.PersonAttention.update` (reindexed when the targets
    change), in plain floats with numpy's order of summation
    (:func:`~withme.attention.probabilistic.float_sum`). ``lik`` (n, slots): the likelihood of
    every row's
    targets (the scene's, then the frame's heads in frame order; ``valid`` marks the row's
    own). Per row: the logged targets, the probabilities, and the expected-W vector over the
    study targets and *no target* (as ``OnlineCore._expected_w``), as its values and the
    study target of each (``np.bincount(dest, weights=values)``, see
    :meth:`~withme.withmeness.expected.OnlineExpectedWithmeness.update_parts`)."""
    n = lik.shape[0]
    dwell = settings.dwell
    none = math.exp(-0.5 * settings.unfocused_at ** 2)
    frame_names = [tuple(row_names[s:e]) for s, e in zip(starts.tolist(), ends.tolist(),
                                                          strict=True)]
    study = {name: k for k, name in enumerate(config.targets)}
    n_study = len(config.targets)
    # every row's own targets in slot order, then no target: one flat list
    own = np.concatenate([valid, np.ones((n, 1), dtype=bool)], axis=1)
    flat = np.concatenate([lik, np.full((n, 1), none)], axis=1)[own].tolist()
    offset = np.concatenate([[0], np.cumsum(own.sum(axis=1))]).tolist()
    Layout = tuple[tuple[str, ...], tuple[int, ...], list[tuple[str, ...]],
                   tuple[str, ...]]
    layouts: dict[tuple[int, int], Layout] = {}
    frame_key: dict[tuple[str, ...], int] = {}
    frame_code = [frame_key.setdefault(fn, len(frame_key)) for fn in frame_names]

    def layout(f: int, k: int) -> Layout:
        fn = frame_names[f]
        names = (*scene_names, *(nm for j, nm in enumerate(fn) if j != k))
        keys = (*names, NO_TARGET) if names else (NO_TARGET,)
        dest = []
        for name in keys:
            mapped = targets_of.get(name, (name,) if name in study else ())
            dest.append(study[mapped[0]] if mapped else n_study)
        cells = [tuple(dict.fromkeys(targets_of.get(name) or (name,))) for name in names]
        cells.append(())
        got = layouts[(frame_code[f], k)] = (names, tuple(dest), cells, keys)
        return got

    row_targets: list[tuple[str, ...]] = [()] * n
    probs: list[Mapping[str, float] | None] = [None] * n
    vectors: list[_Vector | None] = [None] * n
    n_frames = len(frame_t)
    k_list = k_in_frame.tolist()
    # the filter's stay probability between consecutive frames (FocusFilter._predict); the
    # same for everybody, since every frame from a person's first one is a sample of theirs
    stay_of = [1.0] + [math.exp(-max(b - a, 0.0) / dwell)
                       for a, b in itertools.pairwise(frame_t)]
    for rows in person_rows.values():
        f0 = int(fi[rows[0]])
        row_at = [-1] * (n_frames - f0)
        for i, f in zip(rows.tolist(), fi[rows].tolist(), strict=True):
            row_at[f - f0] = i
        events = []
        for f, i in enumerate(row_at, f0):
            k = k_list[i] if i >= 0 else -1
            got = layouts.get((frame_code[f], k))
            events.append(layout(f, k) if got is None else got)
        alpha: list[float] = []
        current: tuple[str, ...] | None = None
        last: Layout | None = None
        n_states = 0
        first = True
        for f, i, got in zip(range(f0, n_frames), row_at, events, strict=True):
            names = got[0]
            if got is not last and (current is None or names != current):
                # PersonAttention._reindex (the filter keeps the time of its last sample)
                n_states = len(names) + 1
                fresh = [1.0 / n_states] * n_states
                if current is not None:
                    where = {name: q for q, name in enumerate(current)}
                    for q, name in enumerate(names):
                        if name in where:
                            fresh[q] = alpha[where[name]]
                    fresh[-1] = alpha[-1]
                    total = float_sum(fresh)
                    fresh = [x / total for x in fresh]
                alpha, current = fresh, names
            last = got
            if i < 0:  # not in the frame: the filter only predicts
                stay = stay_of[f]
                jump = (1.0 - stay) / n_states
                alpha = [stay * x + jump for x in alpha]
                continue
            row = flat[offset[i]:offset[i + 1]] if names else [1.0]
            if first:  # the first sample: nothing to predict from
                first = False
                post = [x * y for x, y in zip(alpha, row, strict=False)]
            else:
                stay = stay_of[f]
                jump = (1.0 - stay) / n_states
                # (the lengths are equal: strict=False is only the faster zip)
                post = [(stay * x + jump) * y for x, y in zip(alpha, row, strict=False)]
            if n_states == 9:  # float_sum, inline (four people, five targets)
                p0, p1, p2, p3, p4, p5, p6, p7, p8 = post
                total = (((p0 + p1) + (p2 + p3)) + ((p4 + p5) + (p6 + p7))) + p8
            elif 8 <= n_states < 16:
                total = (((post[0] + post[1]) + (post[2] + post[3]))
                         + ((post[4] + post[5]) + (post[6] + post[7])))
                for x in post[8:]:
                    total += x
            else:
                total = float_sum(post)
            if not (total > 0 and math.isfinite(total)):
                raise WithmeError(f"t={frame_t[f]}: the observation has no probability "
                                  f"under the model.")
            alpha = [x / total for x in post]
            if names:
                probs[i] = dict(zip(got[3], alpha, strict=False))
                row_targets[i] = got[2][alpha.index(max(alpha))]
                vectors[i] = (alpha, got[1])
            else:
                probs[i] = {NO_TARGET: 1.0}
                vectors[i] = ([1.0], got[1])
    return row_targets, probs, vectors


#: A person's probabilities in one frame for the expected W: the values and the study target
#: (index; the last = no target) each goes to.
_Vector = tuple[list[float], tuple[int, ...]]


def _expected_w(
    rows: NDArray[np.int64],
    frames: NDArray[np.int64],
    persons: NDArray[np.int64],
    vectors: list[_Vector | None],
    config: StudyConfig,
    changes: list[list[tuple[float, str | None]]],
    after: list[tuple[str | None, float]],
    frame_t: list[float],
    window: float | None,
    max_hold: float,
) -> FloatArray:
    """The expected W of every output row: per person, the online accumulator
    (:class:`~withme.withmeness.expected.OnlineExpectedWithmeness`, fed plain floats by
    :meth:`~withme.withmeness.expected.OnlineExpectedWithmeness.update_parts`) told the
    phases exactly as the online core tells them."""
    out = [math.nan] * rows.size
    online: dict[int, OnlineExpectedWithmeness] = {}
    last_frame = -1
    for k, (r, f, p) in enumerate(zip(rows.tolist(), frames.tolist(), persons.tolist(),
                                      strict=True)):
        if f != last_frame:
            for asked, phase in changes[f]:
                for other in online.values():
                    other.set_phase(asked, phase)
            last_frame = f
        tracker = online.get(p)
        if tracker is None:
            tracker = online[p] = OnlineExpectedWithmeness(
                config.targets, config.phases,
                window=config.window if window is None else window, dt=config.tick,
                max_hold=max_hold)
            start_phase, asked = after[f]
            if start_phase is not None:
                tracker.set_phase(asked, start_phase)
        vector = vectors[r] if r >= 0 else None
        out[k] = (tracker.update_parts(frame_t[f], None) if vector is None
                  else tracker.update_parts(frame_t[f], *vector)).w
    return np.array(out, dtype=np.float64)
