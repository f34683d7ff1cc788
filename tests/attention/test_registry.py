"""The registry of attention models: the built-in ones, and a new one chosen by name."""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np
import pytest

from withme.attention.cone import Focus
from withme.attention.models import (
    AttentionSettings,
    FocusEstimate,
    PersonAttention,
    make_attention,
    register_model,
)
from withme.attention.registry import ModelSpec, model_names, model_spec, unregister_model
from withme.data.config import StudyConfig
from withme.data.poses import PoseTable
from withme.defaults import ATTENTION_MODELS, DEFAULT_ATTENTION
from withme.errors import WithmeError
from withme.geometry.scene import Frame, Scene, Sphere
from withme.geometry.transforms import Transform
from withme.pipeline.attend import attend
from withme.pipeline.online import OnlineCore

CONFIG = StudyConfig(name="two", targets=("Robot", "Tablet"),
                     phases={"talk": ("Robot",)})


def test_the_built_in_models_are_registered_in_the_order_of_the_defaults() -> None:
    assert model_names()[:len(ATTENTION_MODELS)] == ATTENTION_MODELS
    assert DEFAULT_ATTENTION in model_names()
    specs = [model_spec(name) for name in ATTENTION_MODELS]
    flags = {s.name: (s.gaze, s.filtered, s.learns) for s in specs if s is not None}
    assert flags == {"paper": (False, False, False), "eyehead": (True, False, False),
                     "probabilistic": (True, True, False), "adaptive": (True, True, True)}
    assert all(s is not None and s.is_person_attention for s in specs)
    assert model_spec("nonesuch") is None
    assert AttentionSettings("probabilistic").spec == model_spec("probabilistic")


def test_registering_checks_the_name_and_the_flags() -> None:
    with pytest.raises(WithmeError, match="already registered"):
        register_model("paper", gaze=False)
    with pytest.raises(WithmeError, match="letters, digits"):
        register_model("a model")
    with pytest.raises(WithmeError, match="follows a gaze"):
        register_model("filtered-cone", gaze=False, filtered=True)
    assert model_spec("filtered-cone") is None
    with pytest.raises(WithmeError, match="cannot be unregistered"):
        unregister_model("paper")
    with pytest.raises(WithmeError, match="unknown attention model 'nonesuch'"):
        AttentionSettings("nonesuch")


class AlwaysTablet:
    """A model of its own: every person in view looks at the target named Tablet."""

    made: ClassVar[list[str | None]] = []

    def __init__(self, settings: AttentionSettings, person: str | None) -> None:
        self.settings = settings
        AlwaysTablet.made.append(person)

    def update(self, t: float, head: Any, view: Any, expected: Any = (),
               skip: int | None = None) -> FocusEstimate:
        if head is None:
            return FocusEstimate(None)
        k = view.names.index("Tablet")
        return FocusEstimate(Focus(("Tablet",), (view.labels[k],), (0.0,)))


@pytest.fixture
def tablet_model() -> Iterator[ModelSpec]:
    AlwaysTablet.made = []
    spec = register_model("always-tablet", factory=AlwaysTablet,
                          summary="everybody looks at the tablet")
    yield spec
    unregister_model("always-tablet")
    assert "always-tablet" not in model_names()


def scene() -> Scene:
    """A robot 0.5 m in front of the camera (between it and the person), a tablet 1.5 m to
    its right (the camera's body frame: x forward, y left, z up)."""
    return Scene([Frame("camera", "world", is_target=False),
                  Frame("Robot", "camera", Transform(translation=[0.5, 0.0, 0.0]),
                        shape=Sphere(0.1)),
                  Frame("Tablet", "camera", Transform(translation=[0.5, -1.5, 0.0]),
                        shape=Sphere(0.1))])


def facing_camera(n: int) -> PoseTable:
    """One person 1 m in front of the camera, looking back at it (at the robot)."""
    # the face's x axis toward the camera (optical -z), its z axis up (optical -y)
    rot = np.column_stack([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    assert np.linalg.det(rot) == pytest.approx(1.0)
    return PoseTable(np.arange(n), np.arange(n) / 10.0, np.ones(n, dtype=np.int64),
                     np.repeat(rot[None], n, axis=0),
                     np.repeat(np.array([[0.0, 0.0, 1.0]]), n, axis=0), np.arange(n) + 2)


def test_a_registered_model_is_chosen_by_name(tablet_model: ModelSpec) -> None:
    assert model_spec("always-tablet") is tablet_model
    assert "always-tablet" in model_names()
    settings = AttentionSettings("always-tablet")
    assert settings.spec.gaze and not settings.spec.filtered
    assert not settings.spec.is_person_attention
    assert isinstance(make_attention(settings, "p"), AlwaysTablet)
    assert isinstance(make_attention(AttentionSettings("eyehead")), PersonAttention)
    # the command line offers it
    from withme.cli.attentionargs import add_attention_arguments

    parser = argparse.ArgumentParser()
    add_attention_arguments(parser)
    assert parser.parse_args(["--attention", "always-tablet"]).attention == "always-tablet"
    # the online core and attend use it: the built-in models see the robot, it the tablet
    poses = facing_camera(30)
    for name, seen in (("paper", ("Robot",)), ("eyehead", ("Robot",)),
                       ("always-tablet", ("Tablet",))):
        result = attend(poses, scene(), CONFIG, [(0.0, 3.0, "talk")], attention=name)
        assert set(result.targets) == {seen}, name
        assert result.w[-1] == (1.0 if seen == ("Robot",) else 0.0)
        assert result.w_expected is None
    assert AlwaysTablet.made == ["p", "person_1"]  # one model per person, by name
    core = OnlineCore(scene(), CONFIG, attention="always-tablet")
    frame = core.step([_Pose(poses.rotation[0], poses.translation[0])], 0.0, ids=[7])
    assert frame.persons[0].targets == ("Tablet",)
    assert frame.persons[0].probabilities is None and frame.persons[0].expected is None
    assert AlwaysTablet.made[-1] == "person_7"


def test_a_registered_filtered_model_gets_an_expected_w(tablet_model: ModelSpec) -> None:
    class Sure(AlwaysTablet):
        def update(self, *args: Any, **kwargs: Any) -> FocusEstimate:
            est = super().update(*args, **kwargs)
            return est if est.focus is None else est._replace(
                probabilities={"Tablet": 0.25, "Robot": 0.75, "none": 0.0})

    register_model("always-tablet", filtered=True, factory=Sure, replace=True)
    result = attend(facing_camera(30), scene(), CONFIG, [(0.0, 3.0, "talk")],
                    attention="always-tablet")
    assert result.w_expected is not None
    assert math.isclose(float(result.w_expected[-1]), 0.75)
    assert result.w[-1] == 0.0


class _Pose:
    def __init__(self, rotation: np.ndarray, translation: np.ndarray) -> None:
        self.rotation, self.translation = rotation, translation
