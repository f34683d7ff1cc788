"""The session data model: a session's persons, and a person never their own target."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from withme.data.config import StudyConfig
from withme.data.session import ONE_PERSON, Session, SessionData
from withme.data.timeline import FocusTimeline, PhaseTimeline

TARGETS = ("Robot", "child", "parent")
CONFIG = StudyConfig(name="s", targets=TARGETS,
                     phases={"talk": ("Robot", "child"), "play": ("parent",)})


def focus(codes: list[int]) -> FocusTimeline:
    return FocusTimeline(TARGETS, np.array(codes, dtype=np.int64), 0.1)


def test_a_person_is_never_their_own_expected_target() -> None:
    phases = PhaseTimeline(("talk", "play"), np.array([0, 0, 1, -1]), 0.1)
    robot = {"child": focus([1, 2, 4, 0]), "parent": focus([1, 1, 1, 1])}
    coding = {"child": focus([1, 1, 4, -1])}
    session = Session("s1", robot, phases, coding, notes=("partial",))
    assert session.persons == ("child", "parent")
    child, parent = session.people()
    assert (child.name, child.person, child.notes) == ("s1", "child", ("partial",))
    assert child.coding is coding["child"] and parent.coding is None
    # talk expects Robot|child, play parent; the child is taken out of the child's own
    np.testing.assert_array_equal(child.expected(CONFIG), [1, 1, 4, 0])
    np.testing.assert_array_equal(parent.expected(CONFIG), [3, 3, 0, 0])
    one = SessionData("s2", focus([1]), PhaseTimeline(("talk",), np.array([0]), 0.1))
    assert one.person == ONE_PERSON
    np.testing.assert_array_equal(one.expected(CONFIG), [3])


def test_withme_0_1_finds_the_session_in_withme_analysis() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        import withme.analysis as old
    with pytest.warns(DeprecationWarning, match="withme.data.session.Session"):
        assert old.Session is Session
    assert old.SessionData is SessionData and old.ONE_PERSON == ONE_PERSON
