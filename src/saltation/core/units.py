"""Units at the edges: one pint registry, parsing and dimension checks.

Inside the compiled kernels everything is an SI float; pint is used only
when a scene is loaded (every dimensional value is checked against its
expected dimension and converted to SI base units once) and when results are
labelled.
"""

from __future__ import annotations

import functools
import math

import pint

ureg = pint.UnitRegistry()
Q_ = ureg.Quantity

#: Human names for the dimensions a scene uses, for error messages.
DIMENSION_NAMES = {
    "[length]": "a length",
    "[time]": "a time",
    "[mass]": "a mass",
    "[length]/[time]": "a velocity",
    "[length]/[time]^2": "an acceleration",
    "[mass]/[length]^3": "a density",
    "[length]^2/[time]": "a kinematic viscosity",
    "[mass]/[time]^2": "a stiffness",
    "[mass]/[time]": "a damping coefficient",
    "[mass]/[length]/[time]^2": "a pressure",
    "[mass]/[length]/[time]": "a dynamic viscosity",
}


def dimension_string(dim) -> str:
    """``[length] / [time] ** 2`` -> ``[length]/[time]^2`` (pint's order)."""
    s = str(dim).replace(" ", "").replace("**", "^")
    return s


def describe(dimension: str) -> str:
    """'a velocity [length]/[time]' for the dimension string of a scene key."""
    name = DIMENSION_NAMES.get(dimension, "a quantity")
    return f"{name} {dimension}"


class UnitParseError(ValueError):
    """Raised by :func:`to_si` with a short reason; the scene loader adds the key path."""


def parse(value) -> pint.Quantity:
    """Parse a string such as ``"250 um"`` into a pint quantity."""
    if isinstance(value, pint.Quantity):
        return value
    if isinstance(value, bool) or not isinstance(value, str):
        raise UnitParseError("not a string with units")
    try:
        q = ureg.Quantity(value)
    except Exception as exc:  # pint raises many kinds here
        raise UnitParseError(f"cannot be read as a quantity ({type(exc).__name__})") from None
    if not isinstance(q, pint.Quantity):
        q = ureg.Quantity(q, "")
    return q


def to_si(value, dimension: str) -> float:
    """Convert ``value`` (string with units or pint quantity) to an SI float.

    ``dimension`` is pint's dimensionality string, e.g. ``"[length]/[time]"``.
    Raises :class:`UnitParseError` when the value cannot be parsed, has the
    wrong dimension or is not finite. A string's conversion is memoised (pint parses one in about
    a millisecond, and a campaign of 126 scenes converts the same few hundred strings thousands of times).

    >>> to_si("250 um", "[length]")
    0.00025
    """
    if isinstance(value, str):
        return _string_to_si(value, dimension)
    return _quantity_to_si(value, dimension)


@functools.lru_cache(maxsize=8192)
def _string_to_si(value: str, dimension: str) -> float:
    return _quantity_to_si(value, dimension)


def _quantity_to_si(value, dimension: str) -> float:
    q = parse(value)
    if dimension_string(q.dimensionality) != dimension_string(ureg.get_dimensionality(dimension)):
        raise UnitParseError("wrong dimension")
    mag = q.to_base_units().magnitude
    try:
        mag = float(mag)
    except (TypeError, ValueError):
        raise UnitParseError("not a scalar") from None
    if not math.isfinite(mag):
        raise UnitParseError("nan" if math.isnan(mag) else "inf")  # the reason names the value (spec.py)
    return mag


@functools.lru_cache(maxsize=256)
def si_unit(dimension: str) -> str:
    """The SI base unit of a dimension, as a short string (``m/s``)."""
    rep = _REPRESENTATIVE.get(dimension)
    if rep is None:
        return "(SI base units)"
    u = ureg.Quantity(1.0, rep).to_base_units().units
    return f"{u:~}".replace(" ", "").replace("**", "^") or "1"


_REPRESENTATIVE = {
    "[length]": "m",
    "[time]": "s",
    "[mass]": "kg",
    "[length]/[time]": "m/s",
    "[length]/[time]^2": "m/s^2",
    "[mass]/[length]^3": "kg/m^3",
    "[length]^2/[time]": "m^2/s",
    "[mass]/[time]^2": "kg/s^2",
    "[mass]/[time]": "kg/s",
    "[mass]/[length]/[time]^2": "Pa",
    "[mass]/[length]/[time]": "Pa*s",
}
