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


def test_redetections_make_a_tracked_person_jump_while_the_people_stay_the_same() -> None:
    """REDETECTED: the people of CONVERSATION of the same seed (the same focus, the same head
    rotations), their measured positions scaled along the camera's ray by an error that
    holds between re-detections and steps at them; the other person's tracked direction
    then jumps by tens of degrees at most."""
    from withme.attention.eyehead import pan_tilt, person_frame
    from withme.synthetic.gaze import REDETECTED

    plain = generate_recording(8, duration=240.0, ranges=CONVERSATION)
    jumpy = generate_recording(8, duration=240.0, ranges=REDETECTED)
    up = np.array([0.0, -1.0, 0.0])
    steps = 0
    for a, b in zip(plain.people, jumpy.people, strict=True):
        assert a.focus == b.focus
        assert np.array_equal(a.rotations, b.rotations)
        assert not a.depth_error.any()
        np.testing.assert_allclose(b.positions, a.positions * (1 + b.depth_error)[:, None])
        changes = np.flatnonzero(np.diff(b.depth_error))
        steps += changes.size
        assert 0.01 < np.abs(b.depth_error).max() < 0.4
    # 1.5 re-detections a minute per person: 12 expected over 4 min and two people
    assert 5 <= steps <= 22, steps
    # person_2 as person_1 sees them: the tracked direction jumps, the true one does not
    def seen(rec: object) -> np.ndarray:
        p1, p2 = rec.people  # type: ignore[attr-defined]
        return np.array([pan_tilt(p2.positions[j] - p1.positions[j],
                                  person_frame(p1.positions[j], up))[0]
                         for j in range(0, len(p1.focus), 11)])
    true_moves = np.abs(np.diff(seen(plain))).max()
    tracked_moves = np.abs(np.diff(seen(jumpy))).max()
    assert true_moves < 3.0 and 8.0 < tracked_moves < 60.0, (true_moves, tracked_moves)


def test_settling_people_turn_their_resting_head_toward_whom_they_attend() -> None:
    """SETTLING: the people and focus of REDETECTED, their resting head direction moving
    toward the mean gaze of the last 30 s: after the robot's opening and a conversation, a
    look at the robot is made with the head turned further toward the other people than
    during the opening (a person who keeps their posture turns it back as far)."""
    from withme.attention.eyehead import pan_tilt, person_frame
    from withme.synthetic.gaze import REDETECTED, SETTLING

    up = np.array([0.0, -1.0, 0.0])
    moved: dict[str, list[float]] = {"kept": [], "settled": []}
    for seed in (1, 2, 3):
        for label, ranges in (("kept", REDETECTED), ("settled", SETTLING)):
            rec = generate_recording(seed, duration=120.0, ranges=ranges)
            for person in rec.people:
                pans = np.array([pan_tilt(r[:, 0], person_frame(p, up))[0]
                                 for r, p in zip(person.rotations, person.positions,
                                                 strict=True)])
                at_robot = np.array([f == ROBOT for f in person.focus])
                late = at_robot & (rec.times > 60.0)
                if late.sum() < 10:
                    continue
                others = np.mean([pan_tilt(o.positions[0] - person.positions[0],
                                           person_frame(person.positions[0], up))[0]
                                  for o in rec.people if o is not person])
                side = np.sign(others)  # toward the other people
                opening = at_robot & (rec.times < CONVERSATION.opening)
                moved[label].append(side * (pans[late].mean() - pans[opening].mean()))
    assert len(moved["settled"]) >= 3
    assert np.mean(moved["settled"]) > np.mean(moved["kept"]) + 5.0, moved
