"""windval.config.units against pint's own definitions and UDUNITS spellings."""

import pint
import pytest

from windval.config.units import conversion_factor, is_angle, is_convertible, parse_units


@pytest.mark.parametrize(
    ("text", "to", "factor"),
    [
        ("m s-1", "m/s", 1.0),
        ("cm/s", "m s-1", 0.01),
        ("knot", "m s-1", 1852 / 3600),
        ("degree", "rad", 3.141592653589793 / 180),
        ("1", "percent", 100.0),
        ("degrees_north", "degree", 1.0),
        ("km h-1", "m s-1", 1 / 3.6),
    ],
)
def test_udunits_strings(text, to, factor):
    assert conversion_factor(text, to) == pytest.approx(factor)
    oracle = pint.UnitRegistry()
    if "-1" not in text and "_" not in text and text != "1":  # spellings plain pint knows
        plain_to = to.replace("m s-1", "m/s")
        assert conversion_factor(text, to) == pytest.approx(oracle.Quantity(1, text).to(plain_to).m)


def test_wrong_dimension_is_an_error():
    assert not is_convertible("degree", "m s-1")
    with pytest.raises(ValueError, match="cannot be converted"):
        conversion_factor("m", "m s-1")
    assert parse_units("m2 s-3") == (1.0, {"m": 2, "s": -3})


def test_angles_are_told_from_other_dimensionless_units():
    for angle in ("degree", "degrees", "deg", "rad", "radian", "arcminute", "degrees_north"):
        assert is_angle(angle), angle
    # pint (like UDUNITS) makes angles dimensionless: is_convertible alone would take these
    for other in ("1", "percent", "count", "m s-1", "K", "", "furlongs per fortnight"):
        assert not is_angle(other), other
    assert is_convertible("1", "degree")
