"""The initial flow of Sec. 2.3: the particle-free profile over the bed surface, then the wind spun up with
the grains held (docs/physics.md).

Two starts (``RunSettings.initial.mode``):

- ``steady`` (the paper): z_b is the highest node where Phi exceeds ``initial.bed_fraction``; the wind is
  integrated in pseudo-time with the drag split implicitly (``kernels.loops.spinup``) until every node's
  momentum residual of the discrete steady equations is below ``initial.tolerance`` rho_f u*^2/dz;
- ``published`` (the authors' code): z_b where Phi first drops to 0.4 walking up from the floor, then
  ``initial.spinup_steps`` steps of the DEM time step with the explicit drag of the coupled scheme.

Every function takes the :class:`~saltation.engine.simulation.Simulation` whose wind it starts.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np

from ..core.errors import SimulationError
from ..kernels.layout import OM, VX, VZ
from ..laws.flow import steady_profile

#: the authors' bed-surface threshold of the published start (their code; the paper says 0.3)
PUBLISHED_BED_FRACTION = 0.4


def bed_surface(sim, fraction: float | None = None) -> float:
    """z_b of the paper's steady start (Sec. 2.3): the highest node where Phi exceeds ``fraction``
    (default: the settings' bed fraction) [m]."""
    fraction = sim.settings.initial.bed_fraction if fraction is None else fraction
    phi = sim.volume_fraction()
    above = np.flatnonzero(phi > fraction)
    return float(sim.z[above[-1]]) if above.size else 0.0


def bed_surface_published(sim) -> float:
    """z_b of the authors' published code: walking up from the floor, the first node with Phi <= 0.4 [m]."""
    phi = sim.volume_fraction()
    below = np.flatnonzero(phi <= PUBLISHED_BED_FRACTION)
    return float(sim.z[below[0]]) if below.size else float(sim.z[-1])


def steady_residual(sim) -> tuple[float, float]:
    """(largest momentum residual of the discrete steady Eq. 6 over every node, in rho_f u*^2/dz;
    drag of the grains on the fluid, in rho_f u*^2) for the wind now and the grains at rest."""
    G = sim.G
    saved = G[[VX, VZ, OM]].copy()
    G[[VX, VZ, OM]] = 0.0
    worst, bed = sim.module.steady_residual(*sim.args())
    G[[VX, VZ, OM]] = saved
    stress = sim.settings.fluid_density * sim.u_star**2
    if stress <= 0.0:
        return math.nan, math.nan
    return float(worst * sim.dz / stress), float(bed / stress)


def _steady_spinup(sim) -> float:
    """The steady start's pseudo-time march; returns its length [s]."""
    init = sim.settings.initial
    dt_s = init.time_step
    check = max(1, int(round(0.05 / dt_s)))  # the residual is tested every 0.05 s or every step
    elapsed = 0.0
    exact = sim.params.newton  # the residual of steady_residual is the flow model's own
    while True:
        before = sim.state.u.copy()
        sim.module.spinup_flow(*sim.args(), dt_s, check, True)
        elapsed += check * dt_s
        if exact:
            residual, _ = steady_residual(sim)
        else:  # rho_f du/dt of the last chunk, the residual of the march's own equations, in rho_f u*^2/dz
            change = np.max(np.abs(sim.state.u - before)) / (check * dt_s)
            residual = change * sim.dz / sim.u_star**2
        if residual < init.tolerance:
            return elapsed
        if elapsed > init.max_time:
            raise SimulationError(
                f"initial flow not steady after {elapsed:.2f} s of spin-up (momentum residual {residual:.2e} "
                f"rho_f u*^2/dz > {sim.settings.name_of('initial.tolerance')} = {init.tolerance:g}); raise "
                f"{sim.settings.name_of('initial.max_time')} or the tolerance")


def start_wind(sim):
    """Sec. 2.3 for ``sim``: the particle-free profile over a wall at z_b, then, for a flow that evolves, the
    wind spun up with the grains held (``steady`` or ``published``, see the module docstring). Sets the wind,
    the mixing length, ``z_bed``, ``spinup_time``, ``u_initial`` and the start's residual and bed drag."""
    init = sim.settings.initial
    flow = sim.coupler.laws["flow"]
    t0 = _time.perf_counter()
    sim.z_bed = bed_surface_published(sim) if init.mode == "published" else bed_surface(sim)
    u, l = steady_profile(sim.nz, sim.dz, sim.z_bed, sim.u_star, sim.settings.viscosity,
                          sim.coupler.laws["mixing_length"])
    sim.state.u[:] = u
    sim.state.l[:] = l
    if flow.evolves and sim.u_star > 0.0:
        G = sim.G
        saved = G[[VX, VZ, OM]].copy()
        G[[VX, VZ, OM]] = 0.0
        if init.mode == "published":
            steps = int(init.spinup_steps)
            sim.module.spinup_flow(*sim.args(), sim.dt, steps, False)
            sim.spinup_time = steps * sim.dt
        else:
            sim.spinup_time = _steady_spinup(sim)
        G[[VX, VZ, OM]] = saved
        sim.state.beta[:] = 0.0  # the implicit drag is a spin-up device only: the coupled run is explicit
    sim.u_initial = sim.state.u.copy()
    if flow.evolves and sim.params.newton:
        sim.initial_residual, sim.initial_bed_drag = steady_residual(sim)
    sim.timings["initial_flow"] = _time.perf_counter() - t0
