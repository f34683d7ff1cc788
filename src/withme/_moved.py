"""The import paths of withme 0.1, kept working after the modules moved (withme 0.2).

withme 0.2 groups its modules into one package per pipeline stage (``withme.attention``,
``withme.geometry.transforms``, ...; see the architecture page of the documentation). Code written
for
0.1 imports the old paths, such as ``from withme.gazemodel import EyeHeadModel``: an import
finder, installed by ``import withme``, answers each old path of :data:`MOVED` with the
module at its new path (the same module object, so that a monkeypatch on either name is seen
by both) and a :class:`DeprecationWarning` that names the new path.

An old module whose name a package now bears (``withme.attention``, ``withme.withmeness.hard``,
``withme.evaluation.agreement``, ``withme.report.html``, ``withme.synthetic.session``) is that
package: its old
names
are handed on by the package's ``__getattr__`` (:func:`forward`), with the same warning.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

#: old module path -> new module path
MOVED: dict[str, str] = {
    "withme.analysis": "withme.evaluation.study",
    "withme.appearance": "withme.people.appearance",
    "withme.attend": "withme.pipeline.attend",
    "withme.attentionmodels": "withme.attention.models",
    "withme.batch.stamps": "withme.io.stamps",
    "withme.camera": "withme.geometry.camera",
    "withme.config": "withme.data.config",
    "withme.dlibresnet": "withme.people.dlibresnet",
    "withme.draw": "withme.pipeline.draw",
    "withme.eyegaze": "withme.attention.eyes",
    "withme.focuseval": "withme.evaluation.frames",
    "withme.focusprob": "withme.attention.probabilistic",
    "withme.gazeadapt": "withme.attention.adaptive",
    "withme.gazemodel": "withme.attention.eyehead",
    "withme.io.cells": "withme.data.cells",
    "withme.labels": "withme.report.labels",
    "withme.online": "withme.pipeline.online",
    "withme.outputs": "withme.pipeline.outputs",
    "withme.outputs.jsonlines": "withme.pipeline.outputs.jsonlines",
    "withme.outputs.record": "withme.io.record",
    "withme.outputs.session": "withme.pipeline.outputs.session",
    "withme.outputs.video": "withme.pipeline.outputs.video",
    "withme.outputs.window": "withme.pipeline.outputs.window",
    "withme.persons": "withme.people.identity",
    "withme.phasefeed": "withme.data.phases",
    "withme.plots": "withme.report.plots",
    "withme.posetable": "withme.data.poses",
    "withme.scene": "withme.geometry.scene",
    "withme.scenecheck": "withme.fitting.check",
    "withme.scenefigures": "withme.fitting.figures",
    "withme.scenefit": "withme.fitting.fit",
    "withme.scenepreview": "withme.fitting.preview",
    "withme.sessionfigure": "withme.report.sessionfigure",
    "withme.sessiontables": "withme.io.sessiontables",
    "withme.softwithmeness": "withme.withmeness.expected",
    "withme.statistics": "withme.evaluation.statistics",
    "withme.synthetic_gaze": "withme.synthetic.gaze",
    "withme.tftree": "withme.geometry.tf",
    "withme.timeline": "withme.data.timeline",
    "withme.tracker": "withme.pipeline.track",
}

#: Names that left the module at an old path's new path for a module of a higher layer (the
#: data model and geometry read no file): old module path -> {name: module that has it now}.
#: ``from withme.camera import read_camera_info`` still works, with the warning that names
#: the new home.
MOVED_NAMES: dict[str, dict[str, str]] = {
    "withme.camera": dict.fromkeys(
        ("read_camera_info", "MAX_CAMERA_FILE", "MAX_IMAGE_SIDE", "PARSE_TIMEOUT"),
        "withme.io.camerafile"),
    "withme.config": dict.fromkeys(("read_config", "check_config"), "withme.io.configfile"),
}


class _Split(ModuleType):
    """An old module whose names now live in two modules: the module at its new path (every
    name read or set, so that a monkeypatch on either name is seen by both), and for the
    names of :data:`MOVED_NAMES`, the module that has them now."""

    def __init__(self, name: str, real: ModuleType, moved: dict[str, str]) -> None:
        super().__init__(name, real.__doc__)
        self.__dict__["_real"] = real
        self.__dict__["_moved"] = moved

    def __getattr__(self, name: str) -> Any:
        new = self.__dict__["_moved"].get(name)
        if new is None:
            return getattr(self.__dict__["_real"], name)
        warnings.warn(f"{self.__name__}.{name} moved to {new}.{name} in withme 0.2; import "
                      "it from there", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(new), name)

    def __setattr__(self, name: str, value: Any) -> None:
        if name.startswith("__"):  # the import system's own attributes: this module's
            super().__setattr__(name, value)
        else:
            setattr(self.__dict__["_real"], name, value)

    def __dir__(self) -> list[str]:
        return sorted({*dir(self.__dict__["_real"]), *self.__dict__["_moved"]})


class _Alias(importlib.abc.Loader):
    """Loads an old path as the module at its new path."""

    def __init__(self, new: str) -> None:
        self.new = new
        self._real_spec: importlib.machinery.ModuleSpec | None = None

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(
            f"{spec.name} moved to {self.new} in withme 0.2; import it from there",
            DeprecationWarning,
            stacklevel=_caller_level(),
        )
        module = importlib.import_module(self.new)
        moved = MOVED_NAMES.get(spec.name)
        if moved is not None:
            return _Split(spec.name, module, moved)
        self._real_spec = module.__spec__
        return module

    def exec_module(self, module: ModuleType) -> None:
        # the import system has set the module's __spec__ to the alias's: give it back its own
        if self._real_spec is not None and not isinstance(module, _Split):
            module.__spec__ = self._real_spec


class _Finder(importlib.abc.MetaPathFinder):
    def find_spec(
        self, fullname: str, path: Sequence[str] | None = None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        if new is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Alias(new))


def _caller_level() -> int:
    """The stack level of the first frame outside importlib and this module."""
    frame = sys._getframe(1)
    level = 1
    while frame is not None and (
        frame.f_code.co_filename.startswith("<frozen importlib")
        or frame.f_code.co_filename == __file__
    ):
        frame = frame.f_back  # type: ignore[assignment]
        level += 1
    return level


def install() -> None:
    """Put the finder of old paths on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        # first: a submodule of an old package path (withme.outputs.session) would otherwise
        # be found by the path finder in the new package's folder, and loaded a second time
        sys.meta_path.insert(0, _Finder())


def forward(package: str, old: str, new: str) -> Callable[[str], Any]:
    """A package's ``__getattr__`` handing on the names of the old module ``old`` from ``new``.

    ``withme.attention`` was the cone's module in 0.1; in 0.2 it is the package of every
    attention model, and ``withme.attention.FieldOfAttention`` is found in
    ``withme.attention.cone``, with a :class:`DeprecationWarning`.
    """

    def __getattr__(name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        module = importlib.import_module(new)
        try:
            value = getattr(module, name)
        except AttributeError:
            raise AttributeError(f"module {package!r} has no attribute {name!r}") from None
        return _hand_on(package, name, f"{old}.{name}", f"{new}.{name}", value)

    return __getattr__


def _hand_on(module: str, name: str, was: str, now: str, value: Any) -> Any:
    """``value``, the 0.1 name ``was`` now found at ``now``, with the warning that says so;
    kept on ``module`` so that it is said once (``from module import name`` asks twice:
    hasattr, then getattr). ``stacklevel=3``: the importing line, past ``__getattr__``."""
    warnings.warn(f"{was} moved to {now} in withme 0.2; import it from there",
                  DeprecationWarning, stacklevel=3)
    setattr(sys.modules[module], name, value)
    return value


def renamed(module: str, names: dict[str, str]) -> Callable[[str], Any]:
    """A module's ``__getattr__`` for the names of withme 0.1 that left it: ``names`` maps an
    old name to ``"new.module:new_name"``. ``from withme.io.posetable import euler_xyz`` still
    works, with a :class:`DeprecationWarning` that names the new home (said once)."""

    def __getattr__(name: str) -> Any:
        target = names.get(name)
        if target is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        new, _, new_name = target.partition(":")
        value = getattr(importlib.import_module(new), new_name)
        return _hand_on(module, name, f"{module}.{name}", f"{new}.{new_name}", value)

    return __getattr__
