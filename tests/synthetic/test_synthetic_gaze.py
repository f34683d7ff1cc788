"""Generated people (withme.synthetic.gaze): the conversation sessions' script."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from withme.synthetic.gaze import (
    CONVERSATION,
    ROBOT,
    PopulationRanges,
    generate_recording,
)


def test_the_robot_opens_then_the_people_talk() -> None:
    rec = generate_recording(5, duration=300.0, n_people=3, ranges=CONVERSATION)
    opening = rec.times < CONVERSATION.opening - 1e-9
    shares = []
    for person in rec.people:
        focus = np.array(person.focus, dtype=object)
        assert all(f == ROBOT for f in focus[opening])  # everyone looks at the robot first
        later = [f for f in focus[~opening] if f is not None]
        at_people = np.mean([f.startswith("person_") for f in later])
        shares.append(at_people)
        assert 0.6 <= person.share[0] <= 0.8
    # 0.8 of the episodes on a target (their lengths random): the frames near it
    assert 0.75 < np.mean(shares) < 0.88 and min(shares) > 0.65, shares
    plain = generate_recording(5, duration=300.0, n_people=3)
    assert plain.people[0].focus[:220] != [ROBOT] * 220


def test_without_the_script_a_seed_gives_the_same_recording_as_before() -> None:
    plain = generate_recording(3, duration=5.0)
    same = generate_recording(3, duration=5.0, ranges=PopulationRanges(opening=0.0, talk=None))
    for a, b in zip(plain.people, same.people, strict=True):
        assert a.focus == b.focus
        assert np.array_equal(a.rotations, b.rotations)
    scripted = generate_recording(3, duration=5.0, ranges=replace(PopulationRanges(),
                                                                  opening=2.0))
    assert scripted.people[0].focus[:44] == [ROBOT] * 44  # 2 s at 22 Hz
