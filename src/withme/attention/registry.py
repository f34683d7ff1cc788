"""The one registry of attention models: name -> :class:`ModelSpec`.

The pipeline never compares model names: it asks a model's spec what it needs to know
(does the model follow a gaze, does it give probabilities, does it learn as it goes).
:func:`register_model` adds a model; the built-in ones, :data:`withme.defaults.ATTENTION_MODELS`,
are registered here, in that order, and are described in :mod:`withme.attention.models`.
The factory may be given as ``"module:name"``, imported on first use, so that listing the
models (``--attention``'s choices) imports no model: this module imports only the
standard library and withme's errors and defaults.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from withme.defaults import ATTENTION_MODELS
from withme.errors import ConfigurationError

#: The factory of the built-in models: one :class:`~withme.attention.models.PersonAttention`
#: per person, whose rules the spec's flags choose.
PERSON_ATTENTION = "withme.attention.models:PersonAttention"


@dataclass(frozen=True)
class ModelSpec:
    """What the pipeline asks of an attention model.

    ``gaze``: the model follows a gaze (the eye-head model, optionally the eyes and a
    person's fitted offsets); ``False``: the paper's cone of the head alone
    (:class:`~withme.attention.cone.AttentionField`, the only model with occlusion).
    ``filtered``: a probability per target and *no target* from a forward filter, so also an
    expected W. ``learns``: it learns each person's target offsets online, so that one
    sample's focus changes the next one's gaze (nothing can be computed ahead of time).
    ``factory(settings, person)``: the model of the person named ``person`` (``None``:
    unnamed) with :class:`~withme.attention.models.AttentionSettings` ``settings``, an object
    with :meth:`~withme.attention.models.PersonAttention.update`; a callable or
    ``"module:name"``. ``summary``: one line for listings.
    """

    name: str
    gaze: bool = True
    filtered: bool = False
    learns: bool = False
    factory: Callable[..., Any] | str = PERSON_ATTENTION
    summary: str = ""

    @property
    def is_person_attention(self) -> bool:
        """Whether the model is :class:`~withme.attention.models.PersonAttention` with the
        rules of these flags (the default factory): then ``withme attend`` may compute it
        over a whole pose table at once, with its arithmetic."""
        return self.factory == PERSON_ATTENTION

    def load(self) -> Callable[..., Any]:
        """The factory, imported if given by name."""
        if not isinstance(self.factory, str):
            return self.factory
        module, _, attr = self.factory.partition(":")
        made: Callable[..., Any] = getattr(importlib.import_module(module), attr)
        return made


_REGISTRY: dict[str, ModelSpec] = {}


def register_model(
    name: str,
    *,
    gaze: bool = True,
    filtered: bool = False,
    learns: bool = False,
    factory: Callable[..., Any] | str = PERSON_ATTENTION,
    summary: str = "",
    replace: bool = False,
) -> ModelSpec:
    """Make the model ``name`` (letters, digits, ``-`` or ``_``) known, with the flags and
    factory of :class:`ModelSpec`; returns its spec. A model that is filtered or learns
    must follow a gaze. Registering a taken name is an error unless ``replace``."""
    if not name or not name.replace("-", "").replace("_", "").isalnum():
        raise ConfigurationError(
            f"Expected a model name of letters, digits, '-' or '_', got {name!r}."
        )
    if name in _REGISTRY and not replace:
        raise ConfigurationError(f"The attention model {name!r} is already registered.")
    if (filtered or learns) and not gaze:
        raise ConfigurationError(
            f"The attention model {name!r}: a model that is filtered or learns "
            "follows a gaze (gaze=True)."
        )
    spec = ModelSpec(name, gaze, filtered, learns, factory, summary)
    _REGISTRY[name] = spec
    return spec


def model_names() -> tuple[str, ...]:
    """The registered model names, the built-in ones first, in registration order."""
    return tuple(_REGISTRY)


def model_spec(name: str) -> ModelSpec | None:
    """The spec of the model ``name``, ``None`` for a name not registered."""
    return _REGISTRY.get(name)


def unregister_model(name: str) -> None:
    """Forget the model ``name`` (not a built-in one)."""
    if name in ATTENTION_MODELS:
        raise ConfigurationError(f"The built-in attention model {name!r} cannot be unregistered.")
    _REGISTRY.pop(name, None)


_BUILT_IN: dict[str, dict[str, Any]] = {
    "paper": {"gaze": False, "summary": "the paper's cone of the head, exactly"},
    "eyehead": {"summary": "a cone about the gaze of an eye-head model"},
    "probabilistic": {"filtered": True, "summary": "probabilities per target over time"},
    "adaptive": {"filtered": True, "learns": True,
                 "summary": "probabilistic, with each person's target offsets learnt online"},
}
for _name in ATTENTION_MODELS:
    register_model(_name, **_BUILT_IN[_name])
