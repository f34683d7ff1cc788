"""The adaptive attention model: target offsets learnt online (withme.attention.adaptive)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from withme.attention.adaptive import MAX_OFFSET, AdaptSettings, PersonGaze, TargetOffsets
from withme.attention.models import AttentionSettings, PersonAttention
from withme.errors import WithmeError
from withme.geometry.transforms import Transform
from withme.synthetic.gaze import (
    PopulationRanges,
    agreement,
    generate_recording,
    run_attention,
)


def test_offsets_start_at_the_prior_and_learn_the_weighted_mean_miss() -> None:
    off = TargetOffsets(AdaptSettings(prior_seconds=2.0, forget=math.inf))
    assert off.offset("Robot") == (0.0, 0.0)
    # 40 samples 0.1 s apart, each missing the robot by (-10, 4) with weight 1
    for k in range(40):
        off.learn(0.1 * k, {"Robot": (-10.0, 4.0)}, {"Robot": 1.0})
    seconds = off.learnt_seconds("Robot")
    assert seconds == pytest.approx(0.05 + 39 * 0.1)  # the first sample counts a fifth
    pan, tilt = off.offset("Robot")
    assert pan == pytest.approx(-10.0 * seconds / (seconds + 2.0))
    assert tilt == pytest.approx(4.0 * seconds / (seconds + 2.0))
    assert off.offset("Tablet") == (0.0, 0.0)  # other targets keep their prior


def test_weights_share_a_sample_and_forgetting_lets_an_offset_move_on() -> None:
    off = TargetOffsets(AdaptSettings(prior_seconds=1.0, forget=5.0))
    for k in range(200):  # 20 s looking with -20 deg of miss, posterior 0.5
        off.learn(0.1 * k, {"A": (-20.0, 0.0)}, {"A": 0.5})
    assert off.offset("A")[0] == pytest.approx(-20 * 2.5 / 3.5, rel=0.02)  # 5 s * 0.5 kept
    for k in range(200, 400):  # then 20 s with +10
        off.learn(0.1 * k, {"A": (10.0, 0.0)}, {"A": 1.0})
    assert off.offset("A")[0] > 5.0  # the old looks are forgotten


def test_misses_beyond_the_largest_offset_are_clipped_and_time_goes_forward() -> None:
    off = TargetOffsets(AdaptSettings(prior_seconds=1e-6, forget=math.inf))
    off.learn(0.0, {"A": (170.0, -100.0)}, {"A": 1.0})
    assert off.offset("A") == pytest.approx((MAX_OFFSET, -MAX_OFFSET), abs=1e-3)
    with pytest.raises(WithmeError, match="time order"):
        off.learn(-1.0, {"A": (0.0, 0.0)}, {"A": 1.0})


@pytest.mark.parametrize("kwargs, match", [
    ({"prior_seconds": 0}, "prior_seconds"),
    ({"prior_seconds": math.nan}, "prior_seconds"),
    ({"forget": -1}, "forget"),
])
def test_bad_settings_are_refused(kwargs: dict[str, float], match: str) -> None:
    with pytest.raises(WithmeError, match=match):
        AdaptSettings(**kwargs)


def test_a_fitted_gaze_is_checked() -> None:
    with pytest.raises(WithmeError, match="within 45"):
        PersonGaze({"Robot": (60.0, 0.0)})
    with pytest.raises(WithmeError, match="tolerance"):
        PersonGaze({}, {}, 0.0)
    assert PersonGaze({"Robot": [1, 2]}).offsets == {"Robot": (1.0, 2.0)}


def test_adaptive_is_probabilistic_exactly_on_the_first_frame() -> None:
    rec = generate_recording(7, duration=2.0)
    person = rec.people[0]
    from withme.geometry.scene import SceneView, Sphere

    names = tuple(rec.targets)
    view = SceneView(0.0, names, names, np.array([rec.targets[n][0] for n in names]),
                     np.repeat(np.eye(3)[None], len(names), 0),
                     tuple(Sphere(rec.targets[n][1]) for n in names))
    head = Transform(person.rotations[0], person.positions[0])
    a = PersonAttention(AttentionSettings("adaptive")).update(0.0, head, view)
    b = PersonAttention(AttentionSettings("probabilistic")).update(0.0, head, view)
    assert a.probabilities == b.probabilities


def test_the_offsets_go_where_a_low_share_person_looks() -> None:
    """People who turn the head only 30-45 % of the way: the fixed model misses their looks
    at the other person; the adaptive one learns where they go."""
    ranges = PopulationRanges(share_pan=(0.3, 0.45), unfocused=0.1)
    fixed, adapted = [], []
    for seed in (11, 12, 13):
        rec = generate_recording(seed, duration=60.0, ranges=ranges)
        fixed += agreement(rec, run_attention(rec, AttentionSettings("probabilistic"))).values()
        adapted += agreement(rec, run_attention(rec, AttentionSettings("adaptive"))).values()
    assert np.mean(adapted) > np.mean(fixed) + 0.05, (fixed, adapted)


def test_an_average_person_loses_little_to_the_adaptation() -> None:
    ranges = PopulationRanges(share_pan=(0.65, 0.75))
    fixed, adapted = [], []
    for seed in (21, 22):
        rec = generate_recording(seed, duration=60.0, ranges=ranges)
        fixed += agreement(rec, run_attention(rec, AttentionSettings("probabilistic"))).values()
        adapted += agreement(rec, run_attention(rec, AttentionSettings("adaptive"))).values()
    assert np.mean(adapted) > np.mean(fixed) - 0.02, (fixed, adapted)
