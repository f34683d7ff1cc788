"""One named constant per default: every parameter of withme's public functions and classes
that is one of the shared settings has that setting's constant as its default (a
``max_hold`` of 1.0 in one place and 0.5 in another is how the online and offline W would
part)."""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from typing import Any

import withme
from withme.attention.cone import DEFAULT_FOV
from withme.attention.probabilistic import DEFAULT_DWELL
from withme.data.config import StudyConfig
from withme.data.timeline import DEFAULT_TICK, GAZE_SHIFT_THRESHOLD, MAX_HOLD
from withme.people.identity import DEFAULT_MAX_PEOPLE
from withme.pose.base import DEFAULT_MAX_FACES
from withme.withmeness.hard import DEFAULT_STEP, DEFAULT_WINDOW

#: parameter name -> its one default
SHARED = {
    "dt": DEFAULT_TICK,
    "tick": DEFAULT_TICK,
    "window": DEFAULT_WINDOW,
    "step": DEFAULT_STEP,
    "max_hold": MAX_HOLD,
    "fov": DEFAULT_FOV,
    "max_faces": DEFAULT_MAX_FACES,
    "max_people": DEFAULT_MAX_PEOPLE,
    "gaze_shift_threshold": GAZE_SHIFT_THRESHOLD,
    "dwell": DEFAULT_DWELL,
}


def _modules() -> list[Any]:
    out = []
    for info in pkgutil.walk_packages(withme.__path__, "withme."):
        if info.name.startswith(("withme.ros", "withme.msg")) or info.name.endswith("__main__"):
            continue  # rospy only in the ROS venv; message definitions; the entry point
        try:
            out.append(importlib.import_module(info.name))
        except ImportError:  # an optional extra that is not installed
            continue
    return out


def _callables(module: Any) -> list[tuple[str, Any]]:
    found = []
    for name, obj in vars(module).items():
        if getattr(obj, "__module__", None) != module.__name__:
            continue  # defined elsewhere (imported)
        if inspect.isfunction(obj):
            found.append((f"{module.__name__}.{name}", obj))
        elif inspect.isclass(obj):
            for meth_name, meth in vars(obj).items():
                if inspect.isfunction(meth):
                    found.append((f"{module.__name__}.{name}.{meth_name}", meth))
    return found


def test_every_shared_setting_defaults_to_its_constant() -> None:
    checked, wrong = 0, []
    for module in _modules():
        for where, fn in _callables(module):
            for p in inspect.signature(fn).parameters.values():
                if p.name in SHARED and p.default is not inspect.Parameter.empty:
                    checked += 1
                    if p.default is not None and p.default != SHARED[p.name]:
                        wrong.append(f"{where}({p.name}={p.default!r})")
    assert wrong == []
    assert checked >= 20  # the walk saw the package (dozens of such parameters)


def test_the_configuration_and_the_commands_use_the_same_defaults() -> None:
    config = StudyConfig(name="x", targets=("a",))
    assert (config.tick, config.window, config.step, config.gaze_shift_threshold) == (
        DEFAULT_TICK, DEFAULT_WINDOW, DEFAULT_STEP, GAZE_SHIFT_THRESHOLD)
    from withme.cli import build_parser

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    commands: dict[str, Any] = sub.choices  # type: ignore[assignment]
    track, pose = commands["track"], commands["pose"]
    assert (track.get_default("fov"), track.get_default("max_people")) == (
        DEFAULT_FOV, DEFAULT_MAX_PEOPLE)
    assert pose.get_default("max_faces") == DEFAULT_MAX_FACES
