"""The spellings of the table cells: the targets cell, persons, phases."""

from __future__ import annotations

import pytest

from withme.data.cells import (
    OTHER_TEXT,
    TARGET_SEPARATOR,
    UNKNOWN_TEXT,
    format_targets,
    person_id,
    person_key,
    phase_cell,
    read_phase_cell,
)


def test_targets_cell() -> None:
    assert format_targets(["Robot", "Tablet"]) == "Robot|Tablet"  # in the order given
    assert format_targets(("Tablet", "Robot")) == "Tablet|Robot"
    assert format_targets(iter(["Robot"])) == "Robot"
    assert format_targets(()) == OTHER_TEXT == "other"
    assert format_targets(None) == UNKNOWN_TEXT == "?"
    cell = format_targets(["A", "B"])
    assert cell.split(TARGET_SEPARATOR) == ["A", "B"]


def test_person_and_phase_cells() -> None:
    assert person_key(3) == "person_3" and person_id("person_3") == person_id(" 3 ") == 3
    with pytest.raises(ValueError):
        person_id("person_x")
    assert phase_cell(None) == phase_cell("") == "-" and phase_cell("Talk") == "Talk"
    assert read_phase_cell("-") == read_phase_cell("") == "" and read_phase_cell(" Talk") == "Talk"
