"""Structured generation (hypothesis): inputs built from their grammar, well-formed or nearly,
so that the checks deep inside each reader are reached. Every example ends in a result or a
WithmeError within the time bound; well-formed examples also give the known answer."""

from __future__ import annotations

import itertools
import math
import string
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st

from fuzz.engine import SEED, TALLY, TIME_LIMIT, Tally, count, time_bound
from withme.data.config import StudyConfig, config_from_dict
from withme.errors import WithmeError

CONFIG = StudyConfig(name="fuzz", targets=("Robot", "Tablet"),
                     aliases={"Robot": ("robot",), "Tablet": ("tablet",)},
                     unknown_labels=("lost_track",), phases={"Presentation": ("Robot",)})
CODES = {"robot": 1, "Robot": 1, "tablet": 2, "Tablet": 2, "other": 0, "lost_track": -1}


def examples(n: int) -> Callable[[Any], Any]:
    """hypothesis settings of the suite: ``n`` examples (scaled), no deadline (the time
    bound is ours), no example database, the suite's seed."""

    def wrap(test: Any) -> Any:
        return seed(SEED)(settings(max_examples=count(n), deadline=None, database=None,
                                   suppress_health_check=list(HealthCheck))(test))

    return wrap


#: stands for a NUL character while the csv module writes (Python 3.10's refuses one)
_NUL = "\ue000withme-nul\ue001"


def csv_text(rows: list[list[Any]]) -> str:
    """CSV text of ``rows`` as Python 3.11's ``csv.writer`` writes it (LF line ends): a NUL
    character, which 3.10's refuses, goes through as a placeholder and is put back."""
    import csv
    import io

    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(
        [[c.replace("\0", _NUL) if isinstance(c, str) else c for c in row] for row in rows]
    )
    return buf.getvalue().replace(_NUL, "\0")


def outcome(name: str, call: Callable[[], Any]) -> Any:
    """Run one example: its result, or None after a WithmeError; tallied under ``name``."""
    tally = TALLY.setdefault(name, Tally())
    tally.inputs += 1
    try:
        with time_bound(TIME_LIMIT):
            result = call()
    except WithmeError:
        tally.errors += 1
        return None
    tally.results += 1
    return result


pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")


@pytest.fixture(scope="module")
def tmp(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One folder for every example of the module (each example rewrites its file)."""
    return tmp_path_factory.mktemp("structured")


def write(tmp: Path, name: str, text: str) -> Path:
    path = tmp / name
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    return path


labels = st.sampled_from(list(CODES)) | st.sampled_from(list(CODES)) | st.text(max_size=12)
garbage_ticks = st.integers(-5, 10**30) | st.text(string.digits + "_+-. ١e", max_size=8)
CODES_CF = {k.casefold(): v for k, v in CODES.items()}


@examples(200)
@given(st.lists(st.tuples(st.integers(0, 5), labels), min_size=1, max_size=40),
       st.none() | st.none() | st.tuples(st.integers(0, 39), garbage_ticks))
def test_robot_logs(tmp: Path, steps: list[tuple[int, str]], garbage: Any) -> None:
    """Ticks that go up (by 0 to 5: repeats too), known and odd labels, sometimes one bad
    tick; a log that is read puts each label on its tick (missing ticks: other; those
    before the first line: unknown, ``before_first_line``'s default)."""
    from withme.io.robotlog import read_robot_log

    lines: list[tuple[Any, str]] = []
    tick = 0
    for step, label in steps:
        tick += step
        lines.append((tick, label))
    if garbage is not None:
        k = garbage[0] % len(lines)
        lines[k] = (garbage[1], lines[k][1])
    text = "".join(f"{t}:{label}\n" for t, label in lines)
    path = write(tmp, "log.csv", text)
    focus = outcome("hypothesis robot log", lambda: read_robot_log(path, CONFIG))
    if focus is None:
        return
    kept = {int(t): label.strip().casefold() for t, label in lines}
    assert len(focus) == max(kept) + 1
    first = min(kept)
    for t in range(len(focus)):
        # a tick the log leaves out is other, before its first line unknown (the default)
        want = CODES_CF.get(kept[t], -1) if t in kept else (-1 if t < first else 0)
        assert int(focus.codes[t]) == want, (t, kept.get(t))


odd_numbers = (st.floats(allow_nan=True, allow_infinity=True) | st.integers(-5, 10**30)
               | st.text(string.digits + "_.-e١", max_size=6))


@examples(150)
@given(st.lists(st.tuples(st.floats(0, 1000), st.floats(0.01, 100),
                          st.sampled_from(["Presentation", "Break", " p ", "x"]) | st.text()),
                max_size=12),
       st.none() | st.tuples(st.integers(0, 11), st.integers(0, 1), odd_numbers))
def test_phase_files(tmp: Path, rows: list[tuple[float, float, str]], garbage: Any) -> None:
    """Phases as start, duration, name (overlaps possible), sometimes one odd number; a file
    that is read is sorted, finite, and without overlaps."""
    from withme.io.phases import read_phases_csv

    table: list[list[Any]] = [[s0, s0 + d, name] for s0, d, name in rows]
    if garbage is not None and table:
        table[garbage[0] % len(table)][garbage[1]] = garbage[2]
    path = write(tmp, "phases.csv", csv_text([["start", "end", "phase"], *table]))
    phases = outcome("hypothesis phases csv", lambda: read_phases_csv(path))
    if phases is None:
        return
    assert phases == sorted(phases)
    for (s0, e0, _), (s1, _, _) in itertools.pairwise(phases):
        assert s0 < e0 <= s1
    assert all(math.isfinite(s) and math.isfinite(e) and e > s for s, e, _ in phases)


@examples(150)
@given(st.lists(st.tuples(st.floats(0, 1e6) | st.floats(0, 100) | odd_numbers,
                          st.lists(st.sampled_from(["Robot", "Tablet", "robot", "x", "?", ""]),
                                   max_size=3)), max_size=20))
def test_focus_logs(tmp: Path, rows: list[tuple[Any, list[str]]]) -> None:
    from withme.io.focuslog import read_focus_log

    text = "t,targets\n" + "".join(f"{t},{'|'.join(names)}\n" for t, names in rows)
    path = write(tmp, "focus.csv", text)
    focus = outcome("hypothesis focus log", lambda: read_focus_log(path, CONFIG))
    if focus is not None:
        assert len(focus) >= 1 and focus.dt == CONFIG.tick


toml_scalars = (st.none() | st.booleans() | st.integers(-10**20, 10**20)
                | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=10))
toml_values = st.recursive(toml_scalars, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=6), inner, max_size=4),
                           max_leaves=12)
plausible = (st.floats(0.001, 100) | st.integers(0, 100) | st.sampled_from(
    ["robot", "Robot", "Tablet", "other", "*.eaf", "capturedFoA.csv", "start", "end", "any"])
    | st.lists(st.sampled_from(["robot", "Robot", "Tablet", "tablet", "x", "other"]),
               max_size=3))
CONFIG_PATHS = [("name",), ("tick",), ("sliding", "window"), ("sliding", "step"),
                ("gaze_shift", "threshold"), ("gaze_shift", "rule"), ("files", "robot_log"),
                ("files", "elan"), ("files", "robot_log_stamp"), ("targets", "Robot"),
                ("targets", "Chair"), ("phases", "Presentation"), ("phases", "New"),
                ("labels", "other"), ("labels", "unknown"), ("tiers", "focus"), ("extra",),
                ("sliding", "extra")]


def edited(base: dict[str, Any], edits: list[tuple[tuple[str, ...], Any]]) -> dict[str, Any]:
    """A deep copy of ``base`` with ``value`` put at each ``path``."""
    import copy

    out = copy.deepcopy(base)
    for path, value in edits:
        node = out
        for key in path[:-1]:
            if not isinstance(node.get(key), dict):
                node[key] = {}
            node = node[key]
        node[path[-1]] = value
    return out


@examples(200)
@given(st.lists(st.tuples(st.sampled_from(CONFIG_PATHS), plausible | plausible | toml_values),
                max_size=3))
def test_configurations(edits: list[tuple[tuple[str, ...], Any]]) -> None:
    """The documentation's study configuration (docs/study.md) with up to three keys set to
    generated values (plausible ones more often than not): a configuration within its
    ranges, or a WithmeError."""
    import hardening as h
    from withme.data.config import tomllib  # tomli on Python 3.10

    data = edited(tomllib.loads(h.CONFIG), edits)
    cfg = outcome("hypothesis config", lambda: config_from_dict(data, "gen.toml"))
    if cfg is not None:
        assert cfg.targets and 0.001 <= cfg.tick <= 60 and cfg.window >= cfg.tick
        assert 0 <= cfg.gaze_shift_threshold <= 60 and not cfg.robot_log.startswith("/")


@examples(200)
@given(st.text(max_size=60) | st.builds(lambda t, p: f'{{"t": {t}, "phase": {p}}}',
                                         st.sampled_from(["1", "1e400", "-1", "null", "true",
                                                          '"x"', "NaN", "[]"]),
                                         st.sampled_from(['"Break"', "null", "3", "[1]",
                                                          '"' + "x" * 50 + '"'])))
def test_live_phase_lines(line: str) -> None:
    from withme.io.phasestream import parse_phase_line

    event = outcome("hypothesis phase line", lambda: parse_phase_line(line))
    if event is not None:
        t, phase = event
        assert t is None or math.isfinite(t)
        assert phase is None or (isinstance(phase, str) and phase == phase.strip() and phase)


vectors = st.lists(st.floats(-2, 2) | st.floats(-2, 2) | st.floats(allow_nan=True,
                   allow_infinity=True) | st.integers(-3, 3) | st.booleans() | st.text(max_size=3),
                   min_size=0, max_size=5)
SCENE_PATHS = [("camera", "position"), ("camera", "look_at"), ("camera", "rpy"),
               ("camera", "quaternion"), ("camera", "parent"), ("frames", "table", "rpy"),
               ("frames", "table", "parent"), ("targets", "Robot", "radius"),
               ("targets", "Robot", "parent"), ("targets", "Robot", "label"),
               ("targets", "Robot", "position"), ("targets", "Tablet", "box"),
               ("targets", "Tablet", "quaternion"), ("targets", "Chair", "position"),
               ("root",), ("name",), ("targets", "Robot", "extra")]
scene_values = (vectors | vectors | st.floats(allow_nan=True) | st.integers(-1, 2)
                | st.sampled_from(["world", "camera", "table", "Robot", "nowhere", ""])
                | toml_values)


@examples(150)
@given(st.lists(st.tuples(st.sampled_from(SCENE_PATHS), scene_values), max_size=3))
def test_scenes(edits: list[tuple[tuple[str, ...], Any]]) -> None:
    """The test scene (without its trajectory file) with up to three keys set to generated
    values: a scene whose every target has a pose, or a WithmeError."""
    import hardening as h
    from withme.data.config import tomllib  # tomli on Python 3.10
    from withme.io.scenefile import scene_from_dict

    text = h.SCENE.replace('trajectory = "tablet.csv"\n', "position = [0.2, 0.3, 0]\n")
    base = tomllib.loads(text)
    data = edited(base, edits)
    scene = outcome("hypothesis scene", lambda: scene_from_dict(data, "gen.toml"))
    if scene is not None:
        view = scene.view(0.0)
        assert set(view.names) == set(scene.targets)
        assert np.all(np.isfinite(view.positions))
