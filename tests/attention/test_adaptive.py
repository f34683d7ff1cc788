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
    CONVERSATION,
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


def test_an_offset_follows_the_reference_by_the_share() -> None:
    """The eye-head model's gaze is ``reference + (head - reference) / share``: with the head
    on a target as before, the miss moves by ``1 - 1 / share`` per degree of reference."""
    shift = (1.0 - 1.0 / 0.69, 0.0)
    off = TargetOffsets(AdaptSettings(prior_seconds=1e-6, forget=math.inf,
                                      follow_reference=True), shift=shift)
    for k in range(20):  # looks at the robot missing it by -9 while the reference is -10
        off.learn(0.1 * k, {"Robot": (-9.0, -6.0)}, {"Robot": 1.0}, (-10.0, -7.0))
    assert off.offset("Robot", (-10.0, -7.0)) == pytest.approx((-9.0, -6.0), abs=1e-4)
    # the reference swings 57 degrees toward the other person: the same head on the robot
    # now shows a gaze 25.6 degrees the other way, and tilt (share 1) does not move
    pan, tilt = off.offset("Robot", (-67.0, 1.0))
    assert pan == pytest.approx(-9.0 + shift[0] * -57.0, abs=1e-4)
    assert pan == pytest.approx(16.6, abs=0.1)
    assert tilt == pytest.approx(-6.0, abs=1e-4)
    assert off.offset("Robot") == pytest.approx((-9.0, -6.0), abs=1e-4)  # the last reference
    fixed = TargetOffsets(AdaptSettings(prior_seconds=1e-6, forget=math.inf,
                                        follow_reference=False), shift=shift)
    fixed.learn(0.0, {"Robot": (-9.0, -6.0)}, {"Robot": 1.0}, (-10.0, -7.0))
    assert fixed.offset("Robot", (-67.0, 1.0)) == pytest.approx((-9.0, -6.0), abs=1e-3)


def test_a_learnt_target_narrows_its_tolerance() -> None:
    off = TargetOffsets(AdaptSettings(prior_seconds=8.0, forget=math.inf, narrow=0.6))
    assert off.tolerance_share("Robot") == 1.0  # nothing learnt: the fixed model's
    for k in range(81):
        off.learn(0.1 * k, {"Robot": (2.0, 0.0)}, {"Robot": 1.0})
    seconds = off.learnt_seconds("Robot")
    assert off.tolerance_share("Robot") == pytest.approx(0.6 + 0.4 * 8.0 / (8.0 + seconds))
    assert off.tolerance_share("Robot") == pytest.approx(0.8, abs=0.01)  # 8 s: half way
    assert off.tolerance_share("Tablet") == 1.0
    fitted = TargetOffsets(AdaptSettings(prior_seconds=8.0, narrow=0.6),
                           PersonGaze({"Robot": (1.0, 0.0)}, {"Robot": 24.0}))
    assert fitted.tolerance_share("Robot") == pytest.approx(0.6 + 0.4 * 8.0 / 24.0)
    assert TargetOffsets(AdaptSettings(narrow=1.0)).tolerance_share("Robot") == 1.0
    with pytest.raises(WithmeError, match="narrow"):
        AdaptSettings(narrow=0.0)
    with pytest.raises(WithmeError, match="narrow"):
        AdaptSettings(narrow=1.5)


def test_in_a_conversation_the_default_beats_constant_offsets_and_the_fixed_model() -> None:
    """Sessions where the robot opens, then the people talk with each other (the mean head
    direction, the eye-head reference, swings from the robot to the other person), of
    people whose pan share is near the fixed model's: offsets learnt as constants went
    stale there and the adaptive model lost to the fixed one; the default (offsets that
    follow the reference and stay anchored where the person looked, learnt tolerances that
    narrow) does not."""
    before = AttentionSettings("adaptive", adapt=AdaptSettings(follow_reference=False,
                                                               narrow=1.0, anchor=0.0))
    assert AttentionSettings().adapt == AdaptSettings(follow_reference=True, narrow=0.6,
                                                      anchor=1.0)
    scores: dict[str, list[float]] = {"probabilistic": [], "before": [], "default": []}
    for seed in (81, 82, 83):
        rec = generate_recording(seed, duration=60.0, ranges=CONVERSATION)
        for label, settings in (("probabilistic", AttentionSettings("probabilistic")),
                                ("before", before), ("default", AttentionSettings())):
            scores[label] += agreement(rec, run_attention(rec, settings)).values()
    mean = {k: float(np.mean(v)) for k, v in scores.items()}
    assert mean["default"] > mean["before"] + 0.03, mean
    assert mean["default"] > mean["probabilistic"], mean


def test_an_anchored_offset_keeps_the_place_looked_at_when_the_target_moves() -> None:
    """``anchor=1``: the person looked at a place while the target was tracked there; when
    the tracked target jumps (a face re-detected at another distance) the learnt place stays
    put, so the offset takes the jump; ``anchor=0``: it moves with the target."""
    for anchor, expected in ((1.0, 5.0 - 17.0), (0.5, 5.0 - 8.5), (0.0, 5.0)):
        off = TargetOffsets(AdaptSettings(prior_seconds=1e-6, forget=math.inf, anchor=anchor))
        for k in range(20):  # the gaze misses person_2, tracked at -95 pan, by +5
            off.learn(0.1 * k, {"person_2": (5.0, 0.0)}, {"person_2": 1.0}, None,
                      {"person_2": (-95.0, -4.0)})
        assert off.offset("person_2", None, (-95.0, -4.0)) == pytest.approx((5.0, 0.0), abs=1e-4)
        pan, tilt = off.offset("person_2", None, (-78.0, -4.0))  # tracked 17 deg further on
        assert pan == pytest.approx(expected, abs=1e-4)
        assert tilt == pytest.approx(0.0, abs=1e-4)
    with pytest.raises(WithmeError, match="anchor"):
        AdaptSettings(anchor=1.5)
