"""Tests of mwd.units: the unit factors against their definitions.

Sources: the international foot is 0.3048 m exactly (1959 agreement);
standard gravity is 9.80665 m/s^2 exactly (3rd CGPM, 1901).
"""

import math

import pytest

from mwd import units


def test_factors():
    assert units.FT == 0.3048
    assert units.G0 == 9.80665
    assert units.DEG * 180 == pytest.approx(math.pi, rel=1e-16)
    assert units.DLS_COURSE_LENGTH == {"m": 30.0, "ft": 100.0}
    # the two DLS course lengths differ: 100 ft is 30.48 m, not 30 m
    assert 100 * units.LENGTH_UNIT["ft"] == pytest.approx(30.48)


def test_check_length_units():
    assert units.check_length_units("ft") == "ft"
    with pytest.raises(ValueError, match="units: unknown length unit 'km'"):
        units.check_length_units("km")


def test_length_and_power_of_ten_text():
    from mwd.units import length_text, power_of_ten_text

    assert [length_text(x) for x in (6.83, 13.4, 1340.0, 537_000.0)] == ["6.8 m", "13 m", "1.3 km", "537 km"]
    assert power_of_ten_text(3e-9) == "10⁻⁸" and power_of_ten_text(2.7e-12) == "10⁻¹¹"
