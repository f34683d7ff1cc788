"""The one registry of head-pose methods: name -> backend.

:func:`register_estimator` adds a method (a :class:`~withme.pose.base.PoseEstimator`
subclass, or the ``"module:Class"`` path of one, imported on first use, so that listing the
methods imports no backend). :func:`create_estimator` makes one by name; with no name it
picks the first registered method whose ``available()`` check passes and warns when that is
not the preferred one.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from withme.errors import BackendUnavailable, ConfigurationError, WithmeWarning

if TYPE_CHECKING:
    from withme.geometry.camera import CameraIntrinsics
    from withme.pose.base import PoseEstimator


@dataclass(frozen=True)
class _Entry:
    name: str
    target: type[PoseEstimator] | str
    summary: str
    available: Callable[[], str | None] | None

    def load(self) -> type[PoseEstimator]:
        if not isinstance(self.target, str):
            return self.target
        module, _, attr = self.target.partition(":")
        cls: type[PoseEstimator] = getattr(importlib.import_module(module), attr)
        return cls


_REGISTRY: dict[str, _Entry] = {}


def register_estimator(
    name: str,
    estimator: type[PoseEstimator] | str,
    summary: str = "",
    available: Callable[[], str | None] | None = None,
    replace: bool = False,
) -> None:
    """Make ``estimator`` the method ``name``. ``estimator`` is a PoseEstimator subclass
    (its ``__init__`` takes ``camera``, ``max_faces``, ``smoothing`` and its own options
    by keyword) or ``"module:Class"``. ``summary`` is one line for ``--help``;
    ``available()`` returns None when the method can run here, else the reason it cannot
    (e.g. a missing package), without importing heavy modules. Methods are tried in
    registration order when none is named. Registering a taken name is an error unless
    ``replace``."""
    if not name or not name.replace("-", "").replace("_", "").isalnum():
        raise ConfigurationError(
            f"Expected a method name of letters, digits, '-' or '_', got {name!r}."
        )
    if name in _REGISTRY and not replace:
        raise ConfigurationError(f"The head-pose method {name!r} is already registered.")
    _REGISTRY[name] = _Entry(name, estimator, summary, available)


def methods() -> tuple[str, ...]:
    """The registered method names, the preferred (default) first."""
    return tuple(_REGISTRY)


def summaries() -> dict[str, str]:
    """Method name -> its one-line summary."""
    return {name: e.summary for name, e in _REGISTRY.items()}


def unavailable_reason(name: str) -> str | None:
    """None when the method can run here, else why not."""
    entry = _entry(name)
    return entry.available() if entry.available is not None else None


def best_method() -> str:
    """The first registered method that can run here (the default)."""
    reasons = []
    for name in _REGISTRY:
        why = unavailable_reason(name)
        if why is None:
            return name
        reasons.append(f"{name}: {why}")
    raise BackendUnavailable("No head-pose method can run here (" + "; ".join(reasons) + ").")


def _entry(name: str) -> _Entry:
    entry = _REGISTRY.get(name)
    if entry is None:
        raise ConfigurationError(
            f"Unknown head-pose method {name!r}; expected one of {', '.join(_REGISTRY)}."
        )
    return entry


def create_estimator(
    method: str | None = None, camera: CameraIntrinsics | None = None, **options: Any
) -> PoseEstimator:
    """A head-pose estimator by name (see :func:`methods`); ``options`` go to its class.
    ``method=None``: the best method that can run here, with a warning naming it when the
    preferred one cannot (and why)."""
    if method is None:
        method = best_method()
        preferred = methods()[0]
        if method != preferred:
            warnings.warn(
                f"head-pose method {preferred!r} is not available "
                f"({unavailable_reason(preferred)}); using {method!r}",
                WithmeWarning,
                stacklevel=2,
            )
    entry = _entry(method)
    why = unavailable_reason(method)
    if why is not None:
        raise BackendUnavailable(f"The head-pose method {method!r} cannot run here: {why}")
    cls = entry.load()
    try:
        return cls(camera=camera, **options)
    except TypeError as exc:
        raise ConfigurationError(f"Invalid option for method {method!r}: {exc}.") from None
