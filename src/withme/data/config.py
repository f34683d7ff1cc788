"""Study configuration: targets and their labels, phases and their expected targets.

A configuration is a TOML file (see ``presets/hri2016.toml`` for a commented example; read
by :func:`withme.io.configfile.read_config`) or a built-in preset name
(:func:`load_preset`). This module is the model, from a mapping
(:func:`config_from_dict`); it reads no file but the presets it ships. Its sections::

    name = "my-study"
    tick = 0.1                      # s
    [gaze_shift] threshold = 0.5    # s;  rule = "other" | "any"
    [sliding]    window = 30.0      # s;  step = 1.0 (s)
    [tiers]      focus = "...";  phases = "..."       # ELAN tier names
    [tiers.roles] Child = "Attention focus"              # coding tier of each person (role)
    [files]      robot_log = "capturedFoA.csv";  elan = "*.eaf"   # globs in a session
                 robot_log_stamp = "start" | "end"   # see withme.io.robotlog
                 before_first_line = "unknown" | "other" | "first"   # see withme.io.robotlog
    [coverage]   tolerance = 10.0 (s);  allow_partial = false   # see withme.io.session
                 max_gap = 60.0 (s)   # longest stretch a robot log may lack lines
    [labels]     other = ["other"];  unknown = ["lost_track"]
    [targets]    Robot = ["robot", "nao"]              # target = its labels
    [phases]     "Story telling" = ["Robot"]           # phase = expected targets
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from withme.data.timeline import MAX_SESSION, UNKNOWN, GazeShiftRule, check_targets, mask_from_names
from withme.defaults import DEFAULT_STEP, DEFAULT_TICK, DEFAULT_WINDOW, GAZE_SHIFT_THRESHOLD
from withme.errors import ConfigurationError, WithmeError, collect, shorten

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

#: Resolved meaning of a label: a tuple of target names (``()`` = other) or ``None`` (unknown).
Meaning = tuple[str, ...] | None

PRESETS: tuple[str, ...] = ("hri2016",)

#: What the robot log says about the time before its first line (see withme.io.robotlog):
#: ``"unknown"`` no estimate yet, ``"other"`` an estimate with no target, ``"first"`` the
#: first logged estimate holds from time 0 (the HRI 2016 analysis script).
BeforeFirstLine = Literal["unknown", "other", "first"]
BEFORE_FIRST_LINE: tuple[str, ...] = ("unknown", "other", "first")


@dataclass(frozen=True)
class StudyConfig:
    """Everything the analysis needs to know about a study. Durations in seconds."""

    name: str
    targets: tuple[str, ...]
    aliases: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    other_labels: tuple[str, ...] = ("other",)
    unknown_labels: tuple[str, ...] = ()
    phases: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    tick: float = DEFAULT_TICK
    gaze_shift_threshold: float = GAZE_SHIFT_THRESHOLD
    gaze_shift_rule: GazeShiftRule = "other"
    window: float = DEFAULT_WINDOW
    step: float = DEFAULT_STEP
    focus_tier: str = "Attention focus"
    phase_tier: str = "Robot state"
    robot_log: str = "capturedFoA.csv"
    robot_log_stamp: Literal["start", "end"] = "start"
    before_first_line: BeforeFirstLine = "unknown"
    elan: str = "*.eaf"
    #: Person (role) -> ELAN tier of that person's coding; empty: ``focus_tier`` is the
    #: coding of the one person (or of every person of a one-person log).
    coding_tiers: Mapping[str, str] = field(default_factory=dict)
    #: Seconds by which the robot log, the coding and the phases may differ in the span of
    #: time they cover before the session is refused (see :func:`withme.io.session.coverage`).
    coverage_tolerance: float = 10.0
    #: Analyse a session whose files do not cover the same span (the report says what is
    #: left out) instead of refusing it.
    allow_partial: bool = False
    #: Longest stretch (s) without a line that a ``TICK:LABEL`` robot log may have: a longer
    #: one is refused (with ``allow_partial``: left out as unknown, with a warning) instead
    #: of being counted as *other* (the HRI 2016 logs' longest is 37 s).
    max_gap: float = 60.0
    source: str = "<built-in>"

    def __post_init__(self) -> None:
        object.__setattr__(self, "targets", check_targets(self.targets))
        problems = _check_numbers(self)
        for phase, expected in self.phases.items():
            for target in expected:
                if target not in self.targets:
                    problems.append(
                        f"phase {phase!r} expects unknown target {target!r} "
                        f"(targets: {', '.join(self.targets)})"
                    )
        for target in self.aliases:
            if target not in self.targets:
                problems.append(f"labels given for unknown target {target!r}")
        if problems:
            raise collect(
                problems, f"Invalid study configuration {self.source}", kind=ConfigurationError
            )
        object.__setattr__(self, "_table", self._label_table())
        object.__setattr__(self, "_index", {name: k for k, name in enumerate(self.targets)})

    def _label_table(self) -> dict[str, Meaning]:
        table: dict[str, Meaning] = {}
        owners: dict[str, str] = {}
        problems: list[str] = []

        def add(label: str, meaning: Meaning, owner: str) -> None:
            key = label.strip().casefold()
            if key in table and table[key] != meaning:
                problems.append(f"label {label!r} means both {owners[key]} and {owner}")
            table[key], owners[key] = meaning, owner

        for target in self.targets:
            add(target, (target,), f"target {target!r}")
            for label in self.aliases.get(target, ()):
                add(label, (target,), f"target {target!r}")
        for label in self.other_labels:
            add(label, (), "other")
        for label in self.unknown_labels:
            add(label, None, "unknown")
        if problems:
            raise collect(
                problems, f"Invalid study configuration {self.source}", kind=ConfigurationError
            )
        return table

    def resolve(self, label: str) -> Meaning:
        """What a label means: target names, ``()`` for other, ``None`` for unknown.

        Raises ``KeyError`` for a label the configuration does not know.
        """
        table: dict[str, Meaning] = self.__dict__["_table"]
        return table[label.strip().casefold()]

    def knows(self, label: str) -> bool:
        return label.strip().casefold() in self.__dict__["_table"]

    def code(self, label: str) -> int:
        """Focus code of a known label over ``targets`` (``UNKNOWN`` for an unknown-focus
        label, ``OTHER`` for other); ``KeyError`` for a label the configuration does not know."""
        meaning = self.resolve(label)
        if meaning is None:
            return UNKNOWN
        return mask_from_names(meaning, self.__dict__["_index"])


#: Plausible ranges (seconds) of the durations of a configuration. The tick is at least
#: 1 ms (no camera or robot log is finer) and at most a minute; the windows fit in a session
#: (at most 7 days); a gaze shift lasts well under a minute.
MIN_TICK, MAX_TICK = 0.001, 60.0
MAX_GAZE_SHIFT = 60.0


def _is_number(value: object) -> bool:
    """A finite real number of a TOML file: an int or a float, never a boolean (an int too
    large for a float is not finite)."""
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _check_numbers(cfg: StudyConfig) -> list[str]:
    problems = []
    tick = cfg.tick if _is_number(cfg.tick) else None
    if tick is None or not MIN_TICK <= tick <= MAX_TICK:
        problems.append(
            f"'tick' must be a number of seconds from {MIN_TICK} to {MAX_TICK:g}, got {cfg.tick!r}"
        )
    for name, value in (("sliding.window", cfg.window), ("sliding.step", cfg.step)):
        low = tick or MIN_TICK
        if not _is_number(value) or not low <= value <= MAX_SESSION:
            problems.append(
                f"'{name}' must be a number of seconds from the tick ({low:g} s) to "
                f"{MAX_SESSION:.0f} (7 days), got {value!r}"
            )
    thr = cfg.gaze_shift_threshold
    if not _is_number(thr) or not 0 <= thr <= MAX_GAZE_SHIFT:
        problems.append(
            f"'gaze_shift.threshold' must be a number of seconds from 0 to "
            f"{MAX_GAZE_SHIFT:g}, got {thr!r}"
        )
    if cfg.robot_log_stamp not in ("start", "end"):
        problems.append(
            f"'files.robot_log_stamp' must be 'start' or 'end', got {cfg.robot_log_stamp!r}"
        )
    if cfg.before_first_line not in BEFORE_FIRST_LINE:
        problems.append(
            "'files.before_first_line' must be one of "
            f"{', '.join(repr(v) for v in BEFORE_FIRST_LINE)}, got {cfg.before_first_line!r}"
        )
    tol = cfg.coverage_tolerance
    if not _is_number(tol) or tol < 0:
        problems.append(f"'coverage.tolerance' must be >= 0 seconds, got {tol!r}")
    gap = cfg.max_gap
    if not _is_number(gap) or gap <= 0:
        problems.append(f"'coverage.max_gap' must be > 0 seconds, got {gap!r}")
    if not isinstance(cfg.allow_partial, bool):
        problems.append(f"'coverage.allow_partial' must be true or false, got "
                        f"{cfg.allow_partial!r}")
    for role, tier in cfg.coding_tiers.items():
        if not isinstance(tier, str) or not tier:
            problems.append(f"'tiers.roles.{role}' must be a tier name, got {tier!r}")
    if cfg.gaze_shift_rule not in ("other", "any"):
        problems.append(f"'gaze_shift.rule' must be 'other' or 'any', got {cfg.gaze_shift_rule!r}")
    return problems


_SECTIONS = {"name", "tick", "gaze_shift", "sliding", "tiers", "files", "labels", "targets",
             "phases", "coverage"}


#: The keys each table may hold (a misspelt key is an error, not a silent default).
_KEYS: dict[str, set[str]] = {
    "gaze_shift": {"threshold", "rule"},
    "sliding": {"window", "step"},
    "tiers": {"focus", "phases", "roles"},
    "files": {"robot_log", "robot_log_stamp", "elan", "before_first_line"},
    "labels": {"other", "unknown"},
    "coverage": {"tolerance", "allow_partial", "max_gap"},
}


def _check_keys_and_types(data: Mapping[str, Any]) -> list[str]:
    """Misspelt keys, and strings that are not strings or not sane file globs."""
    problems: list[str] = []
    if "name" in data and (not isinstance(data["name"], str) or not data["name"].strip()):
        problems.append(f"'name' must be a non-empty string, got {data['name']!r}")
    for table, keys in _KEYS.items():
        section = data.get(table)
        if not isinstance(section, Mapping):
            continue
        unknown = sorted(set(section) - keys)
        if unknown:
            problems.append(
                f"[{table}] has unknown keys {unknown}; expected some of {sorted(keys)}"
            )
        for key in ("focus", "phases", "robot_log", "robot_log_stamp", "elan", "rule"):
            if key in keys and key in section and not (
                isinstance(section[key], str) and section[key].strip()
            ):
                problems.append(f"'{table}.{key}' must be a non-empty string, "
                                f"got {section[key]!r}")
    files = data.get("files")
    if isinstance(files, Mapping):
        for key in ("robot_log", "elan"):
            pattern = files.get(key)
            if isinstance(pattern, str) and pattern.strip():
                reason = _glob_problem(pattern)
                if reason:
                    problems.append(f"'files.{key}' = {shorten(pattern)}: {reason}")
    return problems


def _glob_problem(pattern: str) -> str | None:
    """Why a file pattern cannot name a file inside a session folder (None if it can)."""
    if "\0" in pattern:
        return "holds a NUL character"
    if Path(pattern).is_absolute() or pattern.startswith(("/", "\\", "~")):
        return "must be a file name or glob inside the session folder, not an absolute path"
    if ".." in Path(pattern).parts:
        return "must stay inside the session folder (no '..')"
    if pattern.endswith(("/", "\\")) or "**" in pattern:
        return "must name files of the session folder (no trailing '/', no '**')"
    parts = Path(pattern).parts
    if len(parts) > MAX_GLOB_PARTS:
        return f"has {len(parts)} folder levels; at most {MAX_GLOB_PARTS} are followed"
    longest = max((len(part.encode("utf-8", "surrogateescape")) for part in parts), default=0)
    if longest > MAX_NAME_BYTES:
        return (f"has a name of {longest} bytes; file systems take at most {MAX_NAME_BYTES} "
                "per name")
    return None


#: Folder levels a file pattern may have (a session's files are in it or a few levels down;
#: pathlib's glob recurses once per level)
MAX_GLOB_PARTS = 16
#: Bytes of one file or folder name (NAME_MAX of Linux, macOS and Windows file systems)
MAX_NAME_BYTES = 255


def config_from_dict(data: Mapping[str, Any], source: str = "<dict>") -> StudyConfig:
    """Build and validate a configuration from parsed TOML (see the module docstring)."""
    problems: list[str] = _check_keys_and_types(data)
    unknown = sorted(set(data) - _SECTIONS)
    if unknown:
        problems.append(f"unknown keys {unknown}; expected some of {sorted(_SECTIONS)}")

    def section(key: str) -> Mapping[str, Any]:
        value = data.get(key, {})
        if not isinstance(value, Mapping):
            problems.append(f"[{key}] must be a table, got {type(value).__name__}")
            return {}
        return value

    def strings(value: Any, where: str) -> tuple[str, ...]:
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            problems.append(f"{where} must be a list of strings, got {value!r}")
            return ()
        return tuple(value)

    targets_sec = section("targets")
    phases_sec = section("phases")
    labels = section("labels")
    gaze = section("gaze_shift")
    sliding = section("sliding")
    tiers = section("tiers")
    files = section("files")
    coverage = section("coverage")
    roles = tiers.get("roles", {})
    if not isinstance(roles, Mapping):
        problems.append(f"[tiers.roles] must be a table of role = tier, got {roles!r}")
        roles = {}
    if not targets_sec:
        problems.append("[targets] must name at least one target")
    aliases = {t: strings(v, f"targets.{t!r}") for t, v in targets_sec.items()}
    phases = {p: strings(v, f"phases.{p!r}") for p, v in phases_sec.items()}
    if problems:
        raise collect(problems, f"Invalid study configuration {source}", kind=ConfigurationError)
    defaults = StudyConfig.__dataclass_fields__
    try:
        return StudyConfig(
            name=str(data.get("name", Path(source).stem)),
            targets=tuple(targets_sec),
            aliases=aliases,
            other_labels=strings(labels.get("other", ["other"]), "labels.other"),
            unknown_labels=strings(labels.get("unknown", []), "labels.unknown"),
            phases=phases,
            tick=data.get("tick", defaults["tick"].default),
            gaze_shift_threshold=gaze.get("threshold", defaults["gaze_shift_threshold"].default),
            gaze_shift_rule=gaze.get("rule", "other"),
            window=sliding.get("window", defaults["window"].default),
            step=sliding.get("step", defaults["step"].default),
            focus_tier=str(tiers.get("focus", defaults["focus_tier"].default)),
            coding_tiers=dict(roles),
            phase_tier=str(tiers.get("phases", defaults["phase_tier"].default)),
            robot_log=str(files.get("robot_log", defaults["robot_log"].default)),
            robot_log_stamp=files.get("robot_log_stamp", "start"),
            before_first_line=files.get("before_first_line", "unknown"),
            coverage_tolerance=coverage.get(
                "tolerance", defaults["coverage_tolerance"].default),
            allow_partial=coverage.get("allow_partial", False),
            max_gap=coverage.get("max_gap", defaults["max_gap"].default),
            elan=str(files.get("elan", defaults["elan"].default)),
            source=source,
        )
    except WithmeError as exc:
        if problems:
            raise collect(
                [*problems, str(exc)],
                f"Invalid study configuration {source}",
                kind=ConfigurationError,
            ) from exc
        raise


def load_preset(name: str) -> StudyConfig:
    """A built-in configuration by name (see :data:`PRESETS`)."""
    if name not in PRESETS:
        raise ConfigurationError(
            f"Unknown preset {name!r}; built-in presets: {', '.join(PRESETS)}."
        )
    text = resources.files("withme.presets").joinpath(f"{name}.toml").read_text("utf-8")
    return config_from_dict(tomllib.loads(text), source=f"preset {name!r}")
