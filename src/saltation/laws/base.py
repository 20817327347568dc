"""What every law shares: parameters that carry their unit, SI floats for the kernel, declared grain state.

A law is a frozen attrs class. Each field is declared with :func:`param`
(:mod:`saltation.core.spec`), which records its dimension (a pint
dimensionality string such as ``"[mass]/[time]^2"``), its default as a scene
string with units, bounds and a one-line description. The field *value* is an
SI float, so a law object can be handed to a compiled kernel as
``law.parameters()``, a float64 array in field order. Structure (which kernel)
is fixed when a step is compiled; numbers (the parameters) are arguments, so a
parameter sweep never recompiles.

A law that needs state of its own per grain (a turbulent velocity seen by each
grain, say) declares it in ``grain_state``: a tuple of :class:`GrainField`. The
engine adds one row per field to the grain array of every scene that uses the
law (and none otherwise), names it ``<SLOT>_<NAME>`` in the compiled module
(``DRAG_UT`` for a field ``ut`` of the drag law), fills it with the field's
``initial`` value and keeps it in checkpoints.

Example
-------
>>> from saltation.laws.contact import LinearSpringDashpot
>>> law = LinearSpringDashpot.from_units(stiffness="4.3 N/m")
>>> float(law.parameters()[0])
4.3
"""

from __future__ import annotations

from typing import ClassVar

import attrs
import numpy as np

from ..core.spec import Declared, param  # noqa: F401  (param is re-exported for law authors)


@attrs.frozen
class GrainField:
    """One row of per-grain state a law declares: name (a Python identifier), SI unit, meaning, start value
    (``initial_fixed`` for the fixed grains, when it differs)."""

    name: str
    units: str
    doc: str
    initial: float = 0.0
    initial_fixed: float | None = None

    def __attrs_post_init__(self):
        if not self.name.isidentifier():
            raise ValueError(f"grain field name {self.name!r} is not an identifier")


@attrs.frozen
class Law(Declared):
    """Base of every law: parameters with units, SI floats for the kernel.

    Subclasses set ``name`` (the registered scene name), declare their
    parameters with :func:`param` and, when they need it, their per-grain
    state in ``grain_state``.
    """

    name: ClassVar[str] = ""
    grain_state: ClassVar[tuple] = ()
    #: the numba kernel the compiled step calls for this law's slot (``None``: nothing to compile)
    kernel: ClassVar = None

    def parameters(self) -> np.ndarray:
        """The kernel parameter array: SI floats in field order."""
        return np.array([float(getattr(self, f.name)) for f in self.parameter_fields()], dtype=np.float64)

    # -- what the compiled step needs of a law (the Coupler asks every slot's law the same three things) --
    def step_kernel(self):
        """The kernel compiled into the step for this law's slot; ``None`` leaves an optional slot empty."""
        return type(self).kernel

    def step_parameters(self, env: "StepEnvironment") -> np.ndarray:
        """The slot's parameter array in the compiled step (SI floats); by default :meth:`parameters`."""
        return self.parameters()

    def compile_flags(self) -> dict:
        """Compile-time flags of the step this law sets (``kernels/loops.py``'s flag block); none by default."""
        return {}


@attrs.frozen
class StepEnvironment:
    """What a law's step parameters may depend on beyond the law itself (SI): the fluid's density
    ``fluid_density`` [kg/m^3] and kinematic viscosity ``viscosity`` [m^2/s], the shear velocity
    ``shear_velocity`` [m/s], the flow grid's spacing ``dz`` [m] and the scene's seed ``seed``."""

    fluid_density: float = 1.225
    viscosity: float = 1.4e-5
    shear_velocity: float = 0.0
    dz: float = 1e-3
    seed: int = 0
