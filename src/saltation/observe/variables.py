"""Output variables: what an observer declares it writes, and the values it hands over.

An observer lists its variables in ``outputs`` (:class:`Output`: name,
dimensions, SI units, long name) and returns their values from
``variables(sim)``, as arrays by declared name or as :class:`Variable`
objects that carry their own dimensions and units. Every declared variable
reaches the run's Dataset and file with its units; a value that is neither
declared nor a :class:`Variable` is an error naming the observer, so nothing
an observer computes is dropped silently.

Example
-------
>>> import numpy as np
>>> from saltation.observe.variables import Output, resolve_values
>>> outs = (Output("max_height", ("max_height_time",), "m", "height of the highest grain"),)
>>> v = resolve_values("MaxHeight", outs, {"max_height": np.array([0.1, 0.2])})
>>> v["max_height"].units, v["max_height"].dims
('m', ('max_height_time',))
"""

from __future__ import annotations

from typing import Any

import attrs
import numpy as np

from ..core.errors import SimulationError


@attrs.frozen
class Output:
    """A declared output variable: its name, dimensions, SI units and long name."""

    name: str
    dims: tuple
    units: str
    long_name: str

    def attrs(self) -> dict:
        return {"units": self.units, "long_name": self.long_name}


@attrs.frozen
class Variable:
    """A value with its dimensions and units (for a variable whose shape or units are known only at run time)."""

    dims: tuple
    data: Any
    units: str
    long_name: str


def resolve_values(owner: str, outputs, values: dict) -> dict[str, Variable]:
    """Declared outputs + returned values -> name -> Variable; refuse undeclared plain values."""
    table = {o.name: o for o in outputs}
    out: dict[str, Variable] = {}
    for name, value in values.items():
        if isinstance(value, Variable):
            out[name] = value
        elif name in table:
            o = table[name]
            out[name] = Variable(o.dims, np.asarray(value), o.units, o.long_name)
        else:
            raise SimulationError(f"observer {owner} returned the variable {name!r} without declaring it: add "
                                  f"Output({name!r}, dims, units, long_name) to its outputs, or return a "
                                  "saltation.observe.variables.Variable")
    return out
