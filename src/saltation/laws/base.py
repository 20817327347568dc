"""What every law shares: parameters that carry their unit, SI floats for the kernel.

A law is a frozen attrs class. Each field is declared with :func:`param`,
which records its dimension (a pint dimensionality string such as
``"[mass]/[time]^2"``), its default as a scene string with units, a lower
bound and a one-line description. The field *value* is an SI float, so a law
object can be handed to a compiled kernel as ``law.parameters()``, a float64
array in field order. Structure (which kernel) is fixed when a step is
compiled; numbers (the parameters) are arguments, so a parameter sweep never
recompiles.

Example
-------
>>> from saltation.laws.contact import LinearSpringDashpot
>>> law = LinearSpringDashpot.from_units(stiffness="4.3 N/m")
>>> float(law.parameters()[0])
4.3
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import attrs
import numpy as np

from ..errors import SceneError
from ..units import UnitParseError, describe, si_unit, to_si


def param(default, dimension: str | None = None, doc: str = "", minimum: float | None = None,
          maximum: float | None = None, exclusive_minimum: bool = False, integer: bool = False):
    """Declare a law parameter.

    ``default`` is what a scene would write: a string with units for a
    dimensional value (``"4.3 kg/s^2"``), a number or bool otherwise.
    """
    if dimension is not None:
        si_default = to_si(default, dimension)
    else:
        si_default = default
    meta = dict(dimension=dimension, scene_default=default, doc=doc, minimum=minimum,
                maximum=maximum, exclusive_minimum=exclusive_minimum, integer=integer)
    return attrs.field(default=si_default, metadata={"saltation": meta}, kw_only=True)


def _meta(field) -> dict:
    return field.metadata.get("saltation", {})


def convert_value(path: str, raw, meta: dict):
    """Check one scene value against a parameter declaration; return the SI value."""
    dim = meta.get("dimension")
    if dim is not None:
        if not isinstance(raw, str):
            raise SceneError(path, raw, f"expected {describe(dim)} as a string with units, e.g. \"{meta['scene_default']}\"")
        try:
            value = to_si(raw, dim)
        except UnitParseError:
            raise SceneError(path, raw, f"expected {describe(dim)}") from None
    else:
        default = meta.get("scene_default")
        if isinstance(default, bool):
            if not isinstance(raw, bool):
                raise SceneError(path, raw, "expected true or false")
            return raw
        if isinstance(default, str):
            if not isinstance(raw, str):
                raise SceneError(path, raw, "expected a string")
            return raw
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise SceneError(path, raw, "expected a dimensionless number")
        if meta.get("integer") and not (isinstance(raw, int) or float(raw).is_integer()):
            raise SceneError(path, raw, "expected an integer")
        value = int(raw) if meta.get("integer") else float(raw)
        if math.isnan(value):
            raise SceneError(path, raw, "expected a number, not nan")
    lo, hi = meta.get("minimum"), meta.get("maximum")
    what = f"{describe(dim)} " if dim is not None else "a number "
    unit = f" {si_unit(dim)}" if dim is not None else ""
    if lo is not None:
        if meta.get("exclusive_minimum") and not value > lo:
            raise SceneError(path, raw, f"expected {what}> {lo:g}{unit}")
        if not meta.get("exclusive_minimum") and not value >= lo:
            raise SceneError(path, raw, f"expected {what}>= {lo:g}{unit}")
    if hi is not None and not value <= hi:
        raise SceneError(path, raw, f"expected {what}<= {hi:g}{unit}")
    return value


@attrs.frozen
class Law:
    """Base of every law: parameters with units, SI floats for the kernel.

    Subclasses set ``name`` (the registered scene name) and declare their
    parameters with :func:`param`.
    """

    name: ClassVar[str] = ""

    @classmethod
    def parameter_fields(cls):
        return [f for f in attrs.fields(cls) if "saltation" in f.metadata]

    @classmethod
    def scene_defaults(cls) -> dict[str, Any]:
        """The parameters as a scene section would write them (with units)."""
        return {f.name: _meta(f)["scene_default"] for f in cls.parameter_fields()}

    @classmethod
    def from_scene(cls, section: dict, path: str):
        """Build from a scene section (strings with units); unknown keys are errors."""
        fields = {f.name: f for f in cls.parameter_fields()}
        values = {}
        for key, raw in section.items():
            if key not in fields:
                raise SceneError(f"{path}.{key}", raw,
                                 f"unknown key for {cls.__name__}; expected one of {', '.join(sorted(fields))}")
            values[key] = convert_value(f"{path}.{key}", raw, _meta(fields[key]))
        return cls(**values)

    @classmethod
    def from_units(cls, **kwargs):
        """Build from keyword arguments written as in a scene (``stiffness="4.3 N/m"``)."""
        return cls.from_scene(kwargs, cls.__name__)

    def parameters(self) -> np.ndarray:
        """The kernel parameter array: SI floats in field order."""
        return np.array([float(getattr(self, f.name)) for f in self.parameter_fields()], dtype=np.float64)

    @classmethod
    def describe_parameters(cls) -> list[tuple[str, Any, str | None, str]]:
        """(name, scene default, dimension, doc) for listings and docs."""
        return [(f.name, _meta(f)["scene_default"], _meta(f)["dimension"], _meta(f)["doc"])
                for f in cls.parameter_fields()]
