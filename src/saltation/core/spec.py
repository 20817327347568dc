"""One declaration of a checked value: a scene key, a law's parameter or an observer's parameter.

A :class:`Spec` says what a value may be (its ``kind``, the pint dimension of a
quantity, bounds, choices) and :func:`check` turns what a scene writes into the
SI value, or raises one :class:`~saltation.core.errors.SceneError` naming the key
path, the value and what was expected. The scene schema is a table of Specs; a
law or observer declares its parameters with :func:`param`, an ``attrs`` field
that carries its Spec, and :class:`Declared` gives such a class ``from_scene``,
``scene_defaults`` and ``describe_parameters``. So every value a scene can set is
checked by the same code.

Example
-------
>>> from saltation.core.spec import Spec, check
>>> check("domain.length", "2.5 cm", Spec("quantity", "0.025 m", "length", "[length]", minimum=0.0))
0.025
>>> check("run.threads", 1.5, Spec("int", 1, "threads", minimum=0))
Traceback (most recent call last):
...
saltation.core.errors.SceneError: run.threads = 1.5: expected an integer
"""

from __future__ import annotations

import math
from typing import Any

import attrs

from .errors import SceneError
from .units import UnitParseError, describe, si_unit, to_si

KINDS = ("quantity", "int", "float", "bool", "str", "choice", "timestep", "window", "times", "numbers")


@attrs.frozen
class Spec:
    """One checked value. ``kind`` is quantity | int | float | bool | str | choice | timestep | window.

    ``default`` is what a scene would write (``"0.2 m"`` for a quantity);
    ``finite`` refuses inf for a float (law parameters may be inf, e.g. an
    uncapped friction); ``optional`` keys may be absent from the resolved scene.
    """

    kind: str
    default: Any
    doc: str
    dimension: str | None = None
    minimum: float | None = None
    exclusive_minimum: bool = False
    maximum: float | None = None
    choices: tuple = ()
    optional: bool = False
    finite: bool = True

    def __attrs_post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown Spec kind {self.kind!r}; expected one of {', '.join(KINDS)}")
        if self.kind == "quantity" and self.dimension is None:
            raise ValueError("a quantity Spec needs its dimension")

    def default_si(self):
        """The SI value of the default (``None`` for an optional key without one)."""
        if self.default is None:
            return None
        return check("<default>", self.default, self)


def _bounds(path: str, raw, value: float, spec: Spec) -> None:
    what = f"{describe(spec.dimension)} " if spec.dimension is not None else "a number "
    unit = f" {si_unit(spec.dimension)}" if spec.dimension is not None else ""
    lo, hi = spec.minimum, spec.maximum
    if lo is not None:
        if spec.exclusive_minimum and not value > lo:
            raise SceneError(path, raw, f"expected {what}> {lo:g}{unit}")
        if not spec.exclusive_minimum and not value >= lo:
            raise SceneError(path, raw, f"expected {what}>= {lo:g}{unit}")
    if hi is not None and not value <= hi:
        raise SceneError(path, raw, f"expected {what}<= {hi:g}{unit}")


def _not_finite(path: str, raw, reason: str, name: str, expected: str) -> SceneError:
    """The SceneError of a value pint reads as nan or inf (``reason``, as :func:`~saltation.core.units.to_si`
    gives it): NaN is not ``name`` (``"a length"``); ``expected`` a finite one (``"length [length] > 0 m"``)."""
    if reason == "nan":
        return SceneError(path, raw, f"NaN is not {name}; expected a finite {expected}")
    return SceneError(path, raw, f"expected a finite {expected}, not an infinite one")


def _bounds_text(spec: Spec) -> str:
    """`` > 0 m``, `` >= 0 m/s^2`` ... of a quantity Spec (empty without bounds)."""
    unit = f" {si_unit(spec.dimension)}"
    text = ""
    if spec.minimum is not None:
        text += f" {'>' if spec.exclusive_minimum else '>='} {spec.minimum:g}{unit}"
    if spec.maximum is not None:
        text += f"{',' if text else ''} <= {spec.maximum:g}{unit}"
    return text


def check(path: str, raw, spec: Spec):
    """The SI value of ``raw`` at scene path ``path``, or a SceneError naming the key, value and expectation."""
    kind = spec.kind
    if kind == "quantity":
        if not isinstance(raw, str):
            example = spec.default or f"1 {si_unit(spec.dimension)}"
            raise SceneError(path, raw, f"expected {describe(spec.dimension)} as a string with units, "
                                        f"e.g. \"{example}\"")
        try:
            value = to_si(raw, spec.dimension)
        except UnitParseError as exc:
            if str(exc) in ("nan", "inf"):
                name = describe(spec.dimension)  # "a length [length]"
                raise _not_finite(path, raw, str(exc), name.split(" [")[0],
                                  name.split(" ", 1)[1] + _bounds_text(spec)) from None
            raise SceneError(path, raw, f"expected {describe(spec.dimension)}") from None
    elif kind in ("int", "float"):
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise SceneError(path, raw, f"expected {'an integer' if kind == 'int' else 'a dimensionless number'}")
        if kind == "int":
            if isinstance(raw, float) and not raw.is_integer():
                raise SceneError(path, raw, "expected an integer")
            value = int(raw)
        else:
            value = float(raw)
            if math.isnan(value):
                raise SceneError(path, raw, "expected a number, not nan")
            if spec.finite and not math.isfinite(value):
                raise SceneError(path, raw, "expected a finite number")
    elif kind == "bool":
        if not isinstance(raw, bool):
            raise SceneError(path, raw, "expected true or false")
        return raw
    elif kind == "str":
        if not isinstance(raw, str):
            raise SceneError(path, raw, "expected a string")
        return raw
    elif kind == "choice":
        if raw not in spec.choices:
            raise SceneError(path, raw, f"expected one of {', '.join(spec.choices)}")
        return raw
    elif kind == "timestep":
        if isinstance(raw, str):
            try:
                value = to_si(raw, "[time]")
            except UnitParseError as exc:
                if str(exc) in ("nan", "inf"):
                    raise _not_finite(path, raw, str(exc), "a time",
                                      "time [time] > 0 s or a fraction 0 < f <= 1 of the smallest contact time") from None
                raise SceneError(path, raw, "expected a time [time] or a fraction of the contact time") from None
            if not value > 0:
                raise SceneError(path, raw, "expected a positive time step")
            return ("time", value)
        if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not (0 < raw <= 1):
            raise SceneError(path, raw, "expected a fraction 0 < f <= 1 of the smallest contact time, or a time")
        return ("fraction", float(raw))
    elif kind == "times":  # a list of times, increasing, each > 0 (a schedule's)
        if not isinstance(raw, list):
            raise SceneError(path, raw, "expected a list of times, e.g. [\"3 s\", \"6 s\"]")
        out = []
        for k, item in enumerate(raw):
            try:
                t = to_si(item, "[time]") if isinstance(item, str) else None
            except UnitParseError:
                t = None
            if t is None:
                raise SceneError(f"{path}[{k}]", item, "expected a time [time] as a string with units, e.g. \"3 s\"")
            if not t > 0 or (out and not t > out[-1]):
                raise SceneError(f"{path}[{k}]", item, "expected times after 0 s, each later than the one before")
            out.append(t)
        return tuple(out)
    elif kind == "numbers":  # a list of dimensionless numbers, each within the Spec's bounds
        if not isinstance(raw, list):
            raise SceneError(path, raw, "expected a list of numbers, e.g. [0.045, 0.04]")
        out = []
        for k, item in enumerate(raw):
            if isinstance(item, bool) or not isinstance(item, (int, float)) or not math.isfinite(item):
                raise SceneError(f"{path}[{k}]", item, "expected a finite number")
            _bounds(f"{path}[{k}]", item, float(item), spec)
            out.append(float(item))
        return tuple(out)
    else:  # window
        if not (isinstance(raw, list) and len(raw) == 2):
            raise SceneError(path, raw, "expected [start, end], two times (end may be \"end\")")
        try:
            t0 = to_si(raw[0], "[time]")
            t1 = math.inf if raw[1] == "end" else to_si(raw[1], "[time]")
        except UnitParseError as exc:
            if str(exc) in ("nan", "inf"):
                raise _not_finite(path, raw, str(exc), "a time", "time [time] >= 0 s for start and end (end may be "
                                                       "\"end\")") from None
            raise SceneError(path, raw, "expected [start, end], two times [time] (end may be \"end\")") from None
        if not (0 <= t0 < t1):
            raise SceneError(path, raw, "expected 0 <= start < end")
        return (t0, t1)
    _bounds(path, raw, value, spec)
    return value


def param(default, dimension: str | None = None, doc: str = "", minimum: float | None = None,
          maximum: float | None = None, exclusive_minimum: bool = False, integer: bool = False):
    """Declare a parameter of a law or an observer: an ``attrs`` field whose value is the SI float.

    ``default`` is what a scene would write: a string with units for a
    dimensional value (``"4.3 kg/s^2"``), a number or bool otherwise. The
    field's metadata hold its :class:`Spec` (kind inferred: quantity with a
    dimension, bool, str, int with ``integer``, float otherwise; floats may
    be inf).
    """
    if dimension is not None:
        kind = "quantity"
    elif isinstance(default, bool):
        kind = "bool"
    elif isinstance(default, str):
        kind = "str"
    elif integer:
        kind = "int"
    else:
        kind = "float"
    spec = Spec(kind, default, doc, dimension, minimum, exclusive_minimum, maximum, finite=False)
    return attrs.field(default=check("<default>", default, spec), metadata={"saltation": spec}, kw_only=True)


def spec_of(field) -> Spec | None:
    """The Spec of a field declared with :func:`param` (None for other fields)."""
    return field.metadata.get("saltation")


class Declared:
    """Mixin of attrs classes whose parameters are declared with :func:`param` (laws, observers)."""

    @classmethod
    def parameter_fields(cls):
        """The fields declared with :func:`param` (none for a class that is not an attrs class)."""
        if not attrs.has(cls):
            return []
        return [f for f in attrs.fields(cls) if spec_of(f) is not None]

    @classmethod
    def parameter_specs(cls) -> dict[str, Spec]:
        return {f.name: spec_of(f) for f in cls.parameter_fields()}

    @classmethod
    def scene_defaults(cls) -> dict[str, Any]:
        """The parameters as a scene section would write them (with units)."""
        return {f.name: spec_of(f).default for f in cls.parameter_fields()}

    @classmethod
    def check_parameters(cls, section: dict, path: str) -> dict[str, Any]:
        """Scene values -> SI values by field name; unknown keys are errors naming the known ones."""
        specs = cls.parameter_specs()
        values = {}
        for key, raw in section.items():
            if key not in specs:
                raise SceneError(f"{path}.{key}", raw,
                                 f"unknown key for {cls.__name__}; expected one of {', '.join(sorted(specs))}")
            values[key] = check(f"{path}.{key}", raw, specs[key])
        return values

    @classmethod
    def from_scene(cls, section: dict, path: str):
        """Build from a scene section (strings with units); unknown keys are errors."""
        return cls(**cls.check_parameters(section, path))

    @classmethod
    def from_units(cls, **kwargs):
        """Build from keyword arguments written as in a scene (``stiffness="4.3 N/m"``)."""
        return cls.from_scene(kwargs, cls.__name__)

    @classmethod
    def describe_parameters(cls) -> list[tuple[str, Any, str | None, str]]:
        """(name, scene default, dimension, doc) for listings and docs."""
        return [(f.name, spec_of(f).default, spec_of(f).dimension, spec_of(f).doc) for f in cls.parameter_fields()]
