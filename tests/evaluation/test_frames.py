"""Per-frame comparison of focus codes: names to codes, time matching, confusion, kappa."""

from __future__ import annotations

import numpy as np
import pytest

from withme.data.config import StudyConfig
from withme.evaluation.frames import (
    FocusComparison,
    category_name,
    code_of,
    compare_codes,
    format_comparison,
    match_times,
)
from withme.evaluation.statistics import kappa_from_confusion


def test_compare_codes_orders_targets_then_other() -> None:
    c = compare_codes("p", [1, 2, 0, -1, 1], [1, 0, 0, 2, 2], ("A", "B"))
    assert c.categories == ("A", "B", "other")
    np.testing.assert_array_equal(c.confusion, [[1, 1, 0], [0, 0, 1], [0, 0, 1]])
    assert c.unknown == 1 and c.compared == 4 and c.agreement == pytest.approx(0.5)


def test_match_times() -> None:
    np.testing.assert_array_equal(
        match_times([0.0, 0.1, 0.1502, 0.3], [0.0, 0.1, 0.15, 0.2], 0.0005), [0, 1, 2, -1])
    np.testing.assert_array_equal(match_times([1.0], [1.0], 0.0), [0])


def test_the_kappa_of_a_comparison_is_that_of_its_confusion() -> None:
    c = compare_codes("p", [1, 2, 0, -1, 1], [1, 0, 0, 2, 2], ("A", "B"))
    # p_o = 2/4; coding A A B other, estimate A B other other: p_e = (2*1 + 1*1 + 1*2) / 16
    assert c.kappa == pytest.approx((0.5 - 5 / 16) / (1 - 5 / 16))
    assert c.kappa == kappa_from_confusion(c.confusion)
    empty = FocusComparison("q", (), np.zeros((0, 0), np.int64), 3)
    assert np.isnan(empty.kappa) and np.isnan(empty.agreement)
    text = format_comparison(c)
    assert text.splitlines()[0] == ("person p: 4 frames compared (1 not: unknown), agreement "
                                    "0.500, Cohen's kappa 0.273")


def test_names_to_codes_through_labels_and_patterns() -> None:
    config = StudyConfig(name="c", targets=("Robot", "Other person"),
                         aliases={"Robot": ("robot",), "Other person": ("person_*",)},
                         other_labels=("unfocused",))
    assert code_of(config, ["robot"]) == 1
    assert code_of(config, ["person_7", "Robot"]) == 3
    assert code_of(config, ["unfocused"]) == 0 and code_of(config, []) == 0
    assert code_of(config, None) == -1
    with pytest.raises(KeyError):
        code_of(config, ["sofa"])
    assert [category_name(k, config.targets) for k in (-1, 0, 1, 3)] == [
        "unknown", "other", "Robot", "Robot|Other person"]
