"""Shared fixtures: the optional ``../shared/data`` folder and small study configurations."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from withme.data.config import StudyConfig

# No per-example deadline: a loaded machine (CI shares its 2 cores) must not turn a slow
# example into a failure. In CI (CI=true) the examples are derandomized, so that a run is
# repeatable; locally they stay random, to keep finding new cases.
settings.register_profile("dev", deadline=None)
settings.register_profile("ci", deadline=None, derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

#: the tests folder, and the project (repository) root
TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
SHARED_DATA = ROOT.parent / "shared" / "data"


def shared_path(*parts: str) -> Path:
    """A path under ``../shared/data``; skips the test with a reason when it is absent."""
    path = SHARED_DATA.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"{path} not found: ../shared/data is only in the developers' workspace")
    return path


@pytest.fixture
def shared() -> Path:
    return shared_path()


@pytest.fixture
def abc_config() -> StudyConfig:
    """Three targets; phase 'p' expects A, phase 'q' expects B or C, 'idle' nothing."""
    return StudyConfig(
        name="abc",
        targets=("A", "B", "C"),
        aliases={"A": ("a", "alpha"), "B": ("b",), "C": ("c",)},
        other_labels=("other",),
        unknown_labels=("lost",),
        phases={"p": ("A",), "q": ("B", "C"), "idle": ()},
    )


# the fuzz suite's seed and count in the header, its tally at the end (tests/fuzz/report.py)
from fuzz.report import pytest_report_header, pytest_terminal_summary  # noqa: E402, F401
