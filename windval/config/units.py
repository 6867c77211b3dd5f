"""Units through pint: one registry that understands the UDUNITS strings windval writes.

Every unit conversion in windval reads a ``units`` string (a variable's ``units``
attribute, a descriptor's ``speed_units``, an aircraft parameter's ``units``) and converts
it here, instead of keying factors on variable names. The registry is pint's default one
with a small UDUNITS preprocessor: exponents written as trailing integers (``m s-1``,
``rad2 s-3``), ``1`` for dimensionless, ``degrees_north`` / ``degrees_east``, ``Hz`` in any
case. Angles are dimensionless (radians), as in UDUNITS.

Examples
--------
>>> from windval.config.units import conversion_factor
>>> conversion_factor("cm/s", "m s-1")
0.01
>>> round(conversion_factor("knot", "m s-1"), 6)
0.514444
"""

from __future__ import annotations

import math
import re
from functools import lru_cache

import pint

__all__ = ["UREG", "parse", "conversion_factor", "parse_units", "is_convertible", "is_angle"]

_POWER = re.compile(r"(?<=[A-Za-z_)])(-?\d+)(?=$|[\s*/.()])")
_HZ = re.compile(r"\bhz\b", re.IGNORECASE)


def _udunits(text: str) -> str:
    s = text.strip().replace("·", " ").replace(".", " ")
    s = _HZ.sub("Hz", s)
    return _POWER.sub(r"**\1", s)


#: The one unit registry of windval (pint's defaults plus the UDUNITS spellings above).
UREG = pint.UnitRegistry(preprocessors=[_udunits], autoconvert_offset_to_baseunit=True)
UREG.define("degrees_north = degree")
UREG.define("degrees_east = degree")

_BASE = {"[length]": "m", "[time]": "s", "[mass]": "kg"}


@lru_cache(maxsize=256)
def parse(text: str) -> pint.Unit:
    """The pint unit of a UDUNITS-style string.

    Raises
    ------
    ValueError
        When the string is empty or names an unknown unit.
    """
    if not isinstance(text, str) or not text.strip():
        raise ValueError("empty unit string")
    try:
        return UREG.Quantity(1.0, text).units
    except (pint.errors.PintError, AttributeError, TypeError, SyntaxError, ValueError) as exc:
        raise ValueError(f"unknown unit in {text!r} ({exc})") from None


def is_convertible(units: str, to: str) -> bool:
    """True when ``units`` can be converted to ``to`` (same dimension)."""
    try:
        return parse(units).dimensionality == parse(to).dimensionality
    except ValueError:
        return False


def is_angle(units: str) -> bool:
    """True when ``units`` is an angle (``degree``, ``rad``, ``arcminute`` ...).

    Angles are dimensionless in pint, so :func:`is_convertible` would also accept ``1``,
    ``percent`` or ``count`` for an angle; this asks for radians at the root instead.

    Examples
    --------
    >>> is_angle("rad"), is_angle("degree"), is_angle("1"), is_angle("m s-1")
    (True, True, False, False)
    """
    try:
        root = UREG.Quantity(1.0, parse(units)).to_root_units()
    except ValueError:
        return False
    return dict(root.unit_items()) == {"radian": 1}


@lru_cache(maxsize=256)
def conversion_factor(units: str, to: str) -> float:
    """Multiply a value in ``units`` by this to get it in ``to``.

    Raises
    ------
    ValueError
        When either string cannot be parsed or the dimensions differ.
    """
    try:
        return float(UREG.Quantity(1.0, parse(units)).to(parse(to)).magnitude)
    except pint.errors.DimensionalityError:
        raise ValueError(f"units {units!r} cannot be converted to {to!r}") from None


def parse_units(text: str) -> tuple[float, dict[str, int]]:
    """A unit string as a factor to SI and exponents of m, s and kg.

    Parameters
    ----------
    text : str
        A UDUNITS-style unit string (``"m s-2"``, ``"1/(kg m^2)"``, ``"deg s-1"``).

    Returns
    -------
    factor : float
        Multiply a value in ``text`` units by this to get SI (radians for angles).
    dims : dict of str to int
        Exponents of m, s and kg (zero exponents omitted).

    Raises
    ------
    ValueError
        If the string cannot be parsed, or has a dimension other than length, time, mass.
    """
    base = UREG.Quantity(1.0, parse(text)).to_base_units()
    dims: dict[str, int] = {}
    for dim, exponent in base.dimensionality.items():
        if dim not in _BASE:
            raise ValueError(f"units {text!r} have dimension {dim}; only m, s and kg are used")
        if exponent != int(exponent):
            raise ValueError(f"units {text!r} have a fractional exponent")
        dims[_BASE[dim]] = int(exponent)
    factor = float(base.magnitude)
    if math.isclose(factor, 1.0, rel_tol=1e-15):
        factor = 1.0
    return factor, dims
