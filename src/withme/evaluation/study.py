"""The paper's measures for one session and across sessions (no I/O).

For a session (:class:`~withme.data.session.SessionData`, one person): the robot's estimate
(gaze-shift filtered), the manual coding (optional), and the expected targets per tick, all
on one grid. See :func:`analyze_session`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from withme._moved import forward
from withme.data.config import StudyConfig
from withme.data.session import ONE_PERSON, SessionData
from withme.data.timeline import FocusTimeline, IntArray, PhaseTimeline, filter_gaze_shifts
from withme.evaluation.agreement import (
    Correlation,
    agreement,
    cohen_kappa,
    compared_ticks,
    mean_sd,
    pearson,
    tick_agreement,
    tracking_rate,
)
from withme.withmeness.hard import (
    SlidingWithmeness,
    compute_withmeness,
    sliding_withmeness,
    tick_indicators,
)

if TYPE_CHECKING:
    import pandas as pd

# withme 0.1's ``withme.analysis`` held the session data model too (``Session``): its names
# are handed on from withme.data.session
__getattr__ = forward(__name__, "withme.analysis", "withme.data.session")

@dataclass(frozen=True)
class Interval:
    """A confidence interval ``[lo, hi]`` (same unit as its estimate); NaN if undefined."""

    lo: float
    hi: float

    def __str__(self) -> str:
        if math.isnan(self.lo):
            return "n/a"
        return f"[{self.lo:.3g}, {self.hi:.3g}]"


@dataclass(frozen=True)
class OverlapTest:
    """Sliding-window correlation tested with the effective number of independent pairs
    (overlapping windows are not independent): ``n_eff``, df = n_eff - 2, two-sided p."""

    n: int
    n_eff: float
    p: float

    def __str__(self) -> str:
        if math.isnan(self.p):
            return "n/a"
        p = "p < .001" if self.p < 0.001 else f"p = {self.p:.3f}"
        return f"N_eff = {self.n_eff:.0f} of {self.n} windows, {p}"


@dataclass(frozen=True)
class PhaseRow:
    """Measures over the ticks of one phase: seconds, W (robot, coding), agreement."""

    phase: str
    seconds: float
    withmeness_robot: float
    withmeness_truth: float
    agreement: float


@dataclass(frozen=True)
class SessionResult:
    """The measures of one session (one person). Fractions in [0, 1]; NaN where undefined.

    ``intervals`` holds the 95 % circular block bootstrap interval of each measure (keys
    ``agreement``, ``kappa``, ``withmeness_truth``, ``withmeness_robot``,
    ``withmeness_robot_no_other``), from resamples of ``block_ticks``-tick blocks.
    ``confusion`` counts ticks by (robot, coding) focus over the compared ticks, rows and
    columns labelled ``confusion_labels`` (focus labels as in the tick table).
    ``person`` is the name the analysis gives the person (role, else key); ``key`` and
    ``role`` are as in :class:`~withme.data.session.SessionData` (the tables write them:
    :meth:`cells`).
    """

    name: str
    robot: FocusTimeline  # after the gaze-shift filter
    robot_raw: FocusTimeline
    coding: FocusTimeline | None
    phases: PhaseTimeline
    expected: IntArray
    tracking: float
    agreement: float
    kappa: float
    withmeness_truth: float
    withmeness_robot: float
    withmeness_robot_no_other: float
    sliding_truth: SlidingWithmeness | None
    sliding_robot: SlidingWithmeness
    sliding_r: Correlation = field(default_factory=lambda: Correlation(math.nan, 0, math.nan))
    person: str = ONE_PERSON
    notes: tuple[str, ...] = ()
    intervals: Mapping[str, Interval] = field(default_factory=dict)
    block_ticks: int = 0
    resamples: int = 0
    sliding_test: OverlapTest = field(default_factory=lambda: OverlapTest(0, math.nan, math.nan))
    per_phase: tuple[PhaseRow, ...] = ()
    confusion: NDArray[np.int64] = field(default_factory=lambda: np.zeros((0, 0), np.int64))
    confusion_labels: tuple[str, ...] = ()
    key: str | None = None
    role: str | None = None

    def cells(self) -> tuple[str, str]:
        """The ``person`` and ``role`` cells of the analysis' tables: the person's key and
        role (``-`` for none); a session whose log has no key keeps the analysis' name."""
        return person_cells(self.person, self.key, self.role)

    @property
    def duration(self) -> float:
        return len(self.robot) * self.robot.dt

    def interval(self, measure: str) -> Interval:
        return self.intervals.get(measure, Interval(math.nan, math.nan))

    def to_dataframe(self) -> pd.DataFrame:
        """One row per tick (as ``DIR/sessions/<session>_ticks.csv``, *other* as ``other``)."""
        import pandas as pd

        return pd.DataFrame(tick_columns(self))


#: Bootstrap resamples and confidence level of :func:`analyze_session`.
RESAMPLES = 1000
LEVEL = 0.95

_MEASURES = ("withmeness_truth", "withmeness_robot", "withmeness_robot_no_other",
             "agreement", "kappa")


def _bootstrap(
    robot: FocusTimeline,
    coding: FocusTimeline | None,
    expected: IntArray,
    point: Mapping[str, float],
    resamples: int,
    seed: int,
    level: float,
) -> tuple[dict[str, Interval], int]:
    """Circular block bootstrap intervals of every measure, one set of resamples.

    Each measure is a ratio of per-tick sums (kappa: of per-category counts), so a resample
    needs only the block sums of a few indicator columns. The block length is the largest
    Politis-White length of the measures' linearised per-tick series (``x_i - theta y_i``
    for a ratio ``theta = sum x / sum y``): long enough for the slowest-decaying one.
    """
    from withme.evaluation.statistics import (
        block_bootstrap_sums,
        kappa_from_counts,
        percentile_interval,
        politis_white_block,
    )

    cols: dict[str, np.ndarray] = {}
    c_r, w_r = tick_indicators(robot.codes, expected)
    c_o, w_o = tick_indicators(robot.codes, expected, ignore_other=True)
    cols["withmeness_robot"] = np.stack([w_r, c_r], axis=1)
    cols["withmeness_robot_no_other"] = np.stack([w_o, c_o], axis=1)
    cats: np.ndarray = np.zeros(0, dtype=np.int64)
    if coding is not None:
        c_t, w_t = tick_indicators(coding.codes, expected)
        cols["withmeness_truth"] = np.stack([w_t, c_t], axis=1)
        both = robot.known & coding.known
        agree = both & (robot.codes == coding.codes)
        cols["agreement"] = np.stack([agree, both], axis=1)
        cats = np.unique(np.concatenate([robot.codes[both], coding.codes[both]]))
        rob = (robot.codes[:, None] == cats[None, :]) & both[:, None]
        cod = (coding.codes[:, None] == cats[None, :]) & both[:, None]
        cols["kappa"] = np.concatenate([agree[:, None], both[:, None], rob, cod], axis=1)
    block = 1
    for key in ("withmeness_truth", "withmeness_robot", "withmeness_robot_no_other",
                "agreement"):
        if key not in cols or not math.isfinite(point.get(key, math.nan)):
            continue
        x = cols[key].astype(np.float64)
        block = max(block, politis_white_block(x[:, 0] - point[key] * x[:, 1]))
    names = list(cols)
    widths = [cols[k].shape[1] for k in names]
    matrix = np.concatenate([cols[k] for k in names], axis=1).astype(np.float64)
    sums = block_bootstrap_sums(matrix, block, resamples, np.random.default_rng(seed))
    out: dict[str, Interval] = {}
    offset = 0
    for key, width in zip(names, widths, strict=True):
        part = sums[:, offset : offset + width]
        offset += width
        if key == "kappa":
            k = cats.size
            values = kappa_from_counts(part[:, 0], part[:, 1], part[:, 2 : 2 + k],
                                       part[:, 2 + k :])
        else:
            with np.errstate(invalid="ignore", divide="ignore"):
                values = np.where(part[:, 1] > 0, part[:, 0] / part[:, 1], np.nan)
        if not math.isfinite(point.get(key, math.nan)):
            out[key] = Interval(math.nan, math.nan)
        else:
            out[key] = Interval(*percentile_interval(values, level))
    return out, block


def _per_phase(data: SessionData, robot: FocusTimeline, expected: IntArray) -> list[PhaseRow]:
    phases = data.phases
    c_r, w_r = tick_indicators(robot.codes, expected)
    coding = data.coding
    if coding is not None:
        c_t, w_t = tick_indicators(coding.codes, expected)
        both = robot.known & coding.known
        agree = both & (robot.codes == coding.codes)
    rows = []

    def ratio(num: np.ndarray, den: np.ndarray) -> float:
        d = int(np.count_nonzero(den))
        return float(np.count_nonzero(num)) / d if d else math.nan

    for k, name in enumerate(phases.phases):
        m = phases.codes == k
        if not m.any():
            continue
        rows.append(PhaseRow(
            name,
            float(np.count_nonzero(m)) * robot.dt,
            ratio(w_r & m, c_r & m),
            ratio(w_t & m, c_t & m) if coding is not None else math.nan,
            ratio(agree & m, both & m) if coding is not None else math.nan,
        ))
    return rows


def analyze_session(
    data: SessionData,
    config: StudyConfig,
    resamples: int = RESAMPLES,
    seed: int = 0,
    level: float = LEVEL,
) -> SessionResult:
    """All measures of one session (one person), following the paper's conventions.

    1. the robot's estimate goes through the gaze-shift filter
       (:func:`~withme.data.timeline.filter_gaze_shifts`, ``config.gaze_shift_*``);
    2. with-me-ness (Algorithm 1) from the robot, from the coding, and from the robot
       ignoring ticks measured as *other*; the expected targets never include the person
       themselves;
    3. agreement and Cohen's kappa, robot vs coding, over the ticks where both are known;
    4. sliding with-me-ness (``config.window``, ``config.step``) and the Pearson r between
       the coding-based and the robot-based series, with a test that counts the overlapping
       windows as ``N_eff`` independent pairs (:func:`withme.evaluation.statistics.effective_n`);
    5. a ``level`` confidence interval of every measure: circular block bootstrap,
       ``resamples`` resamples (0: none), block length by Politis & White (seed ``seed``);
    6. W and agreement per phase; the robot-vs-coding confusion of focus labels.
    """
    from withme.evaluation.statistics import confusion, effective_n, pearson_p

    robot = filter_gaze_shifts(data.robot, config.gaze_shift_threshold, config.gaze_shift_rule)
    expected = data.expected(config)
    w_robot = compute_withmeness(robot, expected).w
    w_robot_no_other = compute_withmeness(robot, expected, ignore_other=True).w
    s_robot = sliding_withmeness(robot, expected, config.window, config.step)
    test = OverlapTest(len(s_robot), math.nan, math.nan)
    matrix = np.zeros((0, 0), dtype=np.int64)
    labels: tuple[str, ...] = ()
    if data.coding is not None:
        coding = data.coding
        w_truth = compute_withmeness(coding, expected).w
        s_truth: SlidingWithmeness | None = sliding_withmeness(
            coding, expected, config.window, config.step
        )
        agree = agreement(robot, coding)
        kappa = cohen_kappa(robot, coding)
        assert s_truth is not None
        r = pearson(s_truth.w, s_robot.w)
        if math.isfinite(r.r):
            ok = np.isfinite(s_truth.w) & np.isfinite(s_robot.w)
            n_eff = effective_n(s_truth.w[ok], s_robot.w[ok])
            test = OverlapTest(int(ok.sum()), n_eff, pearson_p(r.r, n_eff - 2))
        both = compared_ticks(robot, coding)
        matrix, cats = confusion(robot.codes[both], coding.codes[both])
        labels = tuple(label_of(robot, int(c)) for c in cats)
    else:
        w_truth = agree = kappa = math.nan
        s_truth = None
        r = Correlation(math.nan, 0, math.nan)
    point = {"withmeness_truth": w_truth, "withmeness_robot": w_robot,
             "withmeness_robot_no_other": w_robot_no_other, "agreement": agree,
             "kappa": kappa}
    intervals: dict[str, Interval] = {}
    block = 0
    if resamples > 0 and len(robot):
        intervals, block = _bootstrap(robot, data.coding, expected, point, resamples, seed,
                                      level)
    return SessionResult(
        name=data.name,
        robot=robot,
        robot_raw=data.robot,
        coding=data.coding,
        phases=data.phases,
        expected=expected,
        tracking=tracking_rate(data.robot),
        agreement=agree,
        kappa=kappa,
        withmeness_truth=w_truth,
        withmeness_robot=w_robot,
        withmeness_robot_no_other=w_robot_no_other,
        sliding_truth=s_truth,
        sliding_robot=s_robot,
        sliding_r=r,
        person=data.person,
        notes=data.notes,
        intervals=intervals,
        block_ticks=block,
        resamples=resamples if intervals else 0,
        sliding_test=test,
        per_phase=tuple(_per_phase(data, robot, expected)),
        confusion=matrix,
        confusion_labels=labels,
        key=data.key,
        role=data.role,
    )


#: The text of *other* and *unknown* in withme's tables (an explicit value, not an empty
#: cell that CSV readers such as pandas would take for a missing value): withme.data.cells.
from withme.data.cells import NO_PHASE_TEXT, format_targets, role_cell  # noqa: E402


def person_cells(person: str, key: str | None, role: str | None) -> tuple[str, str]:
    """The ``person`` and ``role`` cells of a person of the analysis named ``person``
    (role, else key), whose key and role in the session's tables are ``key`` (``None``: a
    log without keys, ``person`` stays) and ``role`` (``None``: none, ``-``)."""
    return (person if key is None else key), role_cell(role)


def label_of(focus: FocusTimeline, code: int) -> str:
    """A focus code as written in tables: targets in vocabulary order joined by ``|``,
    ``other``, or ``?`` (unknown)."""
    return format_targets(focus.names(code))


def _lookup(codes: np.ndarray, label: Callable[[int], str]) -> list[object]:
    """``label(code)`` for every code, computed once per distinct code (NumPy take)."""
    values, inverse = np.unique(codes, return_inverse=True)
    table = np.array([label(int(v)) for v in values], dtype=object)
    out: list[object] = table[inverse.reshape(-1)].tolist()
    return out


def tick_labels(focus: FocusTimeline) -> list[str]:
    """:func:`label_of` for every tick."""
    return [str(x) for x in _lookup(focus.codes, lambda c: label_of(focus, c))]


def tick_columns(result: SessionResult) -> dict[str, list[object]]:
    """The columns of the tick table, in order: time, phase, expected, robot (raw and
    filtered), the Algorithm 1 indicators, and the coding and agreement if coded."""
    robot = result.robot
    c_r, w_r = tick_indicators(robot.codes, result.expected)
    phase_names = [*result.phases.phases, NO_PHASE_TEXT]
    cols: dict[str, list[object]] = {
        "t": np.round(robot.times, 3).tolist(),
        "phase": _lookup(result.phases.codes, lambda c: phase_names[c]),
        "expected": _lookup(result.expected, lambda c: robot.label(c) or "-"),
        "robot_raw": _lookup(result.robot_raw.codes, lambda c: label_of(robot, c)),
        "robot": _lookup(robot.codes, lambda c: label_of(robot, c)),
        "robot_counted": c_r.astype(int).tolist(),
        "robot_with_me": w_r.astype(int).tolist(),
    }
    if result.coding is not None:
        coding = result.coding
        c_t, w_t = tick_indicators(coding.codes, result.expected)
        agree = tick_agreement(robot, coding)
        cols["coding"] = _lookup(coding.codes, lambda c: label_of(coding, c))
        cols["coding_counted"] = c_t.astype(int).tolist()
        cols["coding_with_me"] = w_t.astype(int).tolist()
        cols["agree"] = agree.tolist()
    return cols


#: The measures of ``summary.csv`` with a bootstrap interval: column stem -> result key.
_WITH_INTERVAL: tuple[tuple[str, str, float], ...] = (
    ("agreement_pct", "agreement", 100.0),
    ("kappa", "kappa", 1.0),
    ("withmeness_truth_pct", "withmeness_truth", 100.0),
    ("withmeness_robot_pct", "withmeness_robot", 100.0),
    ("withmeness_robot_no_other_pct", "withmeness_robot_no_other", 100.0),
)

#: Columns of ``summary.csv``, in order: the session, the person (key) and their role
#: (``-`` for none), then each measure with its bootstrap interval (``_lo``, ``_hi``), then
#: the sliding r with its overlap-aware p.
SUMMARY_COLUMNS: tuple[str, ...] = (
    "session",
    "person",
    "role",
    *(c for stem, _, _ in _WITH_INTERVAL for c in (stem, f"{stem}_lo", f"{stem}_hi")),
    "sliding_r",
    "sliding_p_overlap",
)
#: The numeric columns (all but session, person and role).
MEASURE_COLUMNS: tuple[str, ...] = SUMMARY_COLUMNS[3:]
#: The columns whose mean and SD across sessions are given (not the interval bounds, not
#: the p-values).
POINT_COLUMNS: tuple[str, ...] = tuple(c for c in MEASURE_COLUMNS
                                       if not c.endswith(("_lo", "_hi", "_p_overlap")))


def summary_row(result: SessionResult) -> dict[str, float]:
    """The numeric columns of ``summary.csv`` for one session (percent where ``_pct``)."""
    row: dict[str, float] = {}
    for stem, key, scale in _WITH_INTERVAL:
        ci = result.interval(key)
        row[stem] = scale * float(getattr(result, key))
        row[f"{stem}_lo"] = scale * ci.lo
        row[f"{stem}_hi"] = scale * ci.hi
    row["sliding_r"] = result.sliding_r.r
    row["sliding_p_overlap"] = result.sliding_test.p
    return row


@dataclass(frozen=True)
class StudySummary:
    """Across sessions: per-column mean and SD, and truth-vs-robot W correlation.

    ``rows`` is keyed by :func:`result_key` (the session name, or ``session/person`` in a
    session with several persons, ``person`` the analysis' name); ``people`` gives each
    key's ``(session, person, role)`` cells (:meth:`SessionResult.cells`)."""

    rows: dict[str, dict[str, float]]
    mean: dict[str, float]
    sd: dict[str, float]
    truth_vs_robot: Correlation
    people: dict[str, tuple[str, str, str]] = field(default_factory=dict)

    def to_dataframe(self) -> pd.DataFrame:
        """``summary.csv`` as a DataFrame (one row per session and person)."""
        import pandas as pd

        records = [{"session": self.people[k][0], "person": self.people[k][1],
                    "role": self.people[k][2], **row} for k, row in self.rows.items()]
        return pd.DataFrame.from_records(records, columns=list(SUMMARY_COLUMNS))


def result_key(result: SessionResult, several: bool) -> str:
    """The row key of a result: its session name, with ``/person`` if ``several``."""
    return f"{result.name}/{result.person}" if several else result.name


def summarize(results: Sequence[SessionResult]) -> StudySummary:
    """Mean and sample SD of every measure; Pearson r of coding- vs robot-based W."""
    counts: dict[str, int] = {}
    for r in results:
        counts[r.name] = counts.get(r.name, 0) + 1
    keys = [result_key(r, counts[r.name] > 1) for r in results]
    rows = {k: summary_row(r) for k, r in zip(keys, results, strict=True)}
    people = {k: (r.name, *r.cells()) for k, r in zip(keys, results, strict=True)}
    mean: dict[str, float] = {c: math.nan for c in MEASURE_COLUMNS}
    sd: dict[str, float] = dict(mean)
    for col in POINT_COLUMNS:
        mean[col], sd[col] = mean_sd([row[col] for row in rows.values()])
    truth: NDArray[np.float64] = np.array([r.withmeness_truth for r in results], dtype=float)
    robot: NDArray[np.float64] = np.array([r.withmeness_robot for r in results], dtype=float)
    return StudySummary(rows, mean, sd, pearson(truth, robot), people)
