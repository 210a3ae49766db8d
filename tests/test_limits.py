"""The one place for ranges: values in range come back as numbers, others are BadInput naming
the field and the range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from seeknav.errors import BadInput, ConfigError
from seeknav.limits import MAX_BEAMS, MAX_RANGE_M, check_cells, check_count, check_number, check_scan_shape


@pytest.mark.parametrize("value", [0.5, 1, np.float32(0.25), np.int64(2)])
def test_numbers_in_range_come_back_as_floats(value):
    out = check_number(value, "x", lo=0.0, hi=2.0)
    assert isinstance(out, float) and out == float(value)


@pytest.mark.parametrize(("value", "words"), [
    (math.nan, "must be finite"), (math.inf, "must be finite"), (-1.0, "-1 is out of range [0, 2]"),
    (3.0, "3 is out of range [0, 2]"), ("1", "expected a number"), (True, "expected a number"),
    (10**400, "out of range"),
])
def test_numbers_out_of_range_name_the_field_and_the_range(value, words):
    with pytest.raises(BadInput) as err:
        check_number(value, "robot.radius", lo=0.0, hi=2.0, source="s.yaml", line=4)
    assert err.value.field == "robot.radius" and err.value.line == 4 and words in str(err.value)


def test_an_open_lower_end_and_the_callers_error_type():
    with pytest.raises(ConfigError, match=r"0 is out of range \(0, 1\]"):
        check_number(0.0, "dt", lo=0.0, hi=1.0, lo_open=True, error=ConfigError)


def test_counts_are_whole_numbers_in_range():
    assert check_count(3.0, "n", hi=5) == 3
    with pytest.raises(BadInput, match="expected a whole number"):
        check_count(2.5, "n", hi=5)
    with pytest.raises(BadInput, match=r"6 is out of range \[0, 5\]"):
        check_count(6, "n", hi=5)


def test_scan_shape_and_grid_cells():
    check_scan_shape(MAX_BEAMS, MAX_RANGE_M)
    with pytest.raises(BadInput, match="FLASER.num_readings"):
        check_scan_shape(MAX_BEAMS + 1, 10.0, field="FLASER")
    with pytest.raises(BadInput, match="range_max"):
        check_scan_shape(10, 0.0)
    with pytest.raises(BadInput, match="cells, more than"):
        check_cells(100_000, 100_000)
