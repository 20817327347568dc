"""The Coupler: a scene's laws and integrator composed into one compiled step (built once, memoised).

Example
-------
>>> from saltation.engine.coupler import Coupler
>>> from saltation.laws.contact import LinearSpringDashpot
>>> from saltation.laws.drag import NoDrag
>>> from saltation.laws.flow import NoFlow
>>> from saltation.laws.mixing import Duran2012MixingLength
>>> from saltation.kernels.integrators import VelocityVerlet
>>> c = Coupler(LinearSpringDashpot(), NoDrag(), NoFlow(), Duran2012MixingLength(), VelocityVerlet)
>>> dict(c.composition().flags)["HAS_DRAG"], c.flow_kind
(False, 0)
"""

from __future__ import annotations

import math

import attrs
import numpy as np

from ..kernels import codegen
from ..kernels.layout import GrainLayout
from ..kernels.params import SimParams
from ..kernels.state import Grains, RunState
from ..laws.flow import semi_implicit_kernel

FLOW_KINDS = {"none": 0, "frozen": 1, "dynamic": 2}


@attrs.frozen
class Coupler:
    """The laws of one run and the integrator, composed into a compiled step (built once, memoised).

    Swapping a law means building a new Coupler: the compiled step is
    immutable. Laws a run does not use (a drag law named ``none``, a flow
    model of kind ``none``, ``rotation=False``, ``floor=False``, no
    turbulence model or the one named ``none``) are left out of the compiled
    code. ``parallel`` compiles the threaded step. ``turbulence`` (a
    :class:`~saltation.laws.turbulence.TurbulenceModel`, optional) fills the
    optional kernel slot of the same name (``kernels.codegen.OPTIONAL_SLOTS``).
    ``fused`` compiles the fused step (three passes over the grains per step instead of one per stage, the same
    results bit for bit; ``run.fuse_passes``, kernels/loops.py); False gives the stage loops, the reference.
    """

    contact: object
    drag: object
    flow: object
    mixing: object
    integrator: type
    rotation: bool = True
    floor: bool = True
    parallel: bool = False
    turbulence: object = None
    fused: bool = True

    @property
    def flow_kind(self) -> int:
        return FLOW_KINDS[type(self.flow).kind]

    @property
    def has_drag(self) -> bool:
        return type(self.drag).name != "none"

    @property
    def has_turbulence(self) -> bool:
        """A turbulence model with a kernel is named (``none`` has none): the optional slot is filled."""
        return self.turbulence is not None and getattr(type(self.turbulence), "kernel", None) is not None

    def laws(self) -> dict:
        """Kernel slot -> law object (the optional turbulence slot only when filled)."""
        out = {"contact": self.contact, "drag": self.drag, "flow": self.flow, "mixing": self.mixing}
        if self.has_turbulence:
            out["turbulence"] = self.turbulence
        return out

    @property
    def layout(self) -> GrainLayout:
        """The grain rows of this composition (base rows plus the state its laws declare)."""
        return GrainLayout.of_laws(self.laws())

    def composition(self) -> codegen.Composition:
        flow_kernel = type(self.flow).kernel if self.flow_kind == 2 else semi_implicit_kernel
        kernels = (("contact", type(self.contact).kernel), ("drag", type(self.drag).kernel),
                   ("flow", flow_kernel), ("mixing", type(self.mixing).kernel))
        if self.has_turbulence:
            kernels += (("turbulence", type(self.turbulence).kernel),)
        flags = (("HAS_DRAG", self.has_drag), ("FLOW_KIND", self.flow_kind), ("HAS_ROTATION", bool(self.rotation)),
                 ("HAS_FLOOR", bool(self.floor)), ("PARALLEL", bool(self.parallel)))
        return codegen.Composition(kernels, tuple(self.integrator.stages), flags, self.layout, bool(self.fused))

    def law_parameters(self, rho_f: float, nu: float, u_star: float, dz: float, seed: int = 0) -> tuple:
        """(cp, dp, fp, mp): the kernel parameter arrays of the contact, drag, flow and mixing laws.

        With a turbulence model, its parameters ``tp = turbulence.kernel_parameters(seed)`` (``seed``: the
        scene's ``grains.seed``) and their number follow the flow model's in ``fp``.
        """
        fp = self.flow.kernel_parameters(rho_f, nu, u_star, dz)
        if self.has_turbulence:
            tp = self.turbulence.kernel_parameters(seed)
            fp = np.concatenate((fp, tp, [float(tp.size)]))
        return (self.contact.parameters(), self.drag.kernel_parameters(rho_f, nu), fp, self.mixing.parameters())

    def build(self):
        """The compiled module (``run_chunk``, ``forces``, ``spinup_flow`` ...)."""
        return codegen.build(self.composition())

    def compile(self):
        """Build and compile every entry point now (numba compiles lazily otherwise); returns the module."""
        module = self.build()
        warm_up(module, self)
        return module


def warm_up(module, coupler: Coupler):
    """Call each entry point once on a two-grain toy state, so that compilation happens here."""
    g = Grains(np.array([0.0, 0.5e-3]), np.zeros(2), np.full(2, 1e-4), np.zeros(2), np.zeros(2), np.zeros(2),
               np.zeros(2, bool))
    state = RunState.allocate(g.pack(1.0, coupler.layout), nm=2, nz=2, windows=np.array([[0.0, 1.0]]))
    params = (SimParams().pack(), *coupler.law_parameters(1.0, 1e-5, 0.0, 1e-3))
    module.run_chunk(0, 0, *state.args(), *params)
    module.forces(*state.args(), *params)
    module.spinup_flow(*state.args(), *params, 1e-9, 0, True)
    module.steady_residual(*state.args(), *params)


def time_step(contact, d_min: float, rho_p: float, kind: str, value: float) -> tuple[float, float, float]:
    """(dt, t_c, stability limit) [s] for the smallest grain present (Sec. 2.2, docs/physics.md).

    ``t_c`` is the duration of a collision of two of the smallest grains
    (``m_eff = m/2``); the time step is ``value`` t_c (``kind = "fraction"``)
    or ``value`` seconds (``kind = "time"``). The caller refuses a dt above
    the stability limit.
    """
    m = rho_p * math.pi / 6.0 * d_min**3
    m_eff = 0.5 * m
    tc = contact.collision_time(m_eff, 0.5 * d_min)
    limit = contact.stability_limit(m_eff, 0.5 * d_min)
    dt = value * tc if kind == "fraction" else value
    return dt, tc, limit
