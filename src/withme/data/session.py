"""A recorded session as the analysis takes it: each person's robot focus and manual coding
(optional) and one phase timeline, all on one tick grid (see :mod:`withme.data.timeline`).

:class:`Session` is a session with a person axis (as :func:`withme.io.session.load_people`
reads a folder); :class:`SessionData` is one person of it, what
:func:`withme.evaluation.study.analyze_session` measures. No I/O, no measure.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from withme.data.config import StudyConfig
from withme.data.timeline import FocusTimeline, IntArray, PhaseTimeline

#: The person of a one-person log when the configuration names no single role.
ONE_PERSON = "person"


@dataclass(frozen=True)
class SessionData:
    """One person of one session on one grid: robot estimate, manual coding (or None),
    phases. ``notes`` say what the session's files leave out (see
    :func:`withme.io.session.coverage`).

    ``person`` is the name the analysis gives them (their role, else their key: the name of
    their coding and of them as a target); ``key`` their key ``person_<id>`` in the
    session's tables (``None``: a log without one, such as the HRI 2016 robot logs, where
    ``person`` is all there is) and ``role`` their role there (``None``: none)."""

    name: str
    robot: FocusTimeline
    phases: PhaseTimeline
    coding: FocusTimeline | None = None
    person: str = ONE_PERSON
    notes: tuple[str, ...] = ()
    key: str | None = None
    role: str | None = None

    def expected(self, config: StudyConfig) -> IntArray:
        """Expected-target mask per tick; a person is never their own expected target."""
        mask = self.phases.expected(config.phases, self.robot.targets)
        if self.person in self.robot.targets:
            mask = mask & ~(1 << self.robot.targets.index(self.person))
        return np.asarray(mask, dtype=np.int64)


@dataclass(frozen=True)
class Session:
    """A session with a person axis: each person's robot focus (and coding), one phase
    timeline, one grid. ``robot`` maps person -> focus, in the order of the log;
    ``keys`` person -> their key and role in the session's tables (see :class:`SessionData`;
    a person without an entry has no key)."""

    name: str
    robot: Mapping[str, FocusTimeline]
    phases: PhaseTimeline
    coding: Mapping[str, FocusTimeline] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    keys: Mapping[str, tuple[str, str | None]] = field(default_factory=dict)

    @property
    def persons(self) -> tuple[str, ...]:
        return tuple(self.robot)

    def person(self, person: str) -> SessionData:
        """One person's data, for :func:`withme.evaluation.study.analyze_session`."""
        key, role = self.keys.get(person, (None, None))
        return SessionData(self.name, self.robot[person], self.phases,
                           self.coding.get(person), person, self.notes, key, role)

    def people(self) -> list[SessionData]:
        return [self.person(p) for p in self.robot]
