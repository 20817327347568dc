"""The initial flow of Sec. 2.3: the particle-free profile over the bed surface, then the wind spun up with
the grains held (docs/physics.md).

Two starts (``RunSettings.initial.mode``):

- ``steady`` (the paper): z_b is the highest node where Phi exceeds ``initial.bed_fraction``; the wind is
  integrated in pseudo-time with the drag split implicitly (``kernels.loops.spinup``) until every node's
  momentum residual of the discrete steady equations is below ``initial.tolerance`` rho_f u*^2/dz;
  If the march has not converged by ``initial.max_time`` because it has stalled (:func:`stalled`), it goes
  on with the mixing length held across the nodes of still air inside the bed (:func:`_still_air_start`);
  ``initial_note`` says so. A march that is still converging, or one that converges neither way, is an
  error;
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
from ..kernels.params import SP_TOPFREE
from ..laws.flow import steady_profile

#: below this wind [u*] the fallback of an unconverged steady march holds the mixing length (:func:`_still_air_start`)
STILL_AIR = 1e-5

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


def stalled(history) -> bool:
    """Whether a march's residuals (one per check, in order) have stopped falling: the smallest of the last
    quarter is above half the smallest before it. A march that still gains a factor 2 per quarter of its
    length is converging, only slowly (raise ``initial.max_time``); one that does not is on a cycle or an
    orbit about its fixed point (:func:`_still_air_start`)."""
    history = np.asarray(history, dtype=float)
    k = history.size // 4
    if k < 2:
        return False
    return bool(np.min(history[-k:]) > 0.5 * np.min(history[:-k]))


def _steady_spinup(sim) -> float:
    """The steady start's pseudo-time march; returns its length [s]."""
    init = sim.settings.initial
    dt_s = init.time_step
    check = max(1, int(round(0.05 / dt_s)))  # the residual is tested every 0.05 s or every step
    elapsed = 0.0
    exact = sim.params.newton  # the residual of steady_residual is the flow model's own
    history = []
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
        history.append(residual)
        if elapsed > init.max_time:
            head = (f"initial flow not steady after {elapsed:.2f} s of spin-up (momentum residual {residual:.2e} "
                    f"rho_f u*^2/dz > {sim.settings.name_of('initial.tolerance')} = {init.tolerance:g})")
            if not (exact and stalled(history)):
                raise SimulationError(f"{head}; raise {sim.settings.name_of('initial.max_time')} or the tolerance")
            more = _still_air_start(sim, dt_s, residual)
            if more is not None:
                return elapsed + more
            raise SimulationError(
                f"{head}: the march had stalled, and did not converge in {init.max_time:g} s more with the mixing "
                f"length held in the still air of the bed either; raise {sim.settings.name_of('initial.max_time')} "
                "or the tolerance")


def _still_nodes(u, eps: float):
    """The nodes where ``|u_j| < eps`` [m/s], the wall node (u = 0, not a node of Eq. 8's march) left out."""
    held = np.abs(u) < eps
    held[0] = False
    return held


def _held_length(sim, law, params, held, out):
    """A3 / Eq. 8 marched over the wind now with ``u_j = 0`` on the nodes ``held`` (l constant across them),
    written into ``out`` [m] and returned."""
    type(law).kernel(params, np.where(held, 0.0, sim.state.u), out, sim.dz, sim.settings.viscosity, sim.u_star,
                     False)
    return out


def _held_residual(sim, law, params, held) -> float:
    """The largest momentum residual of the discrete steady Eq. 6-7 [rho_f u*^2/dz] for the wind now and the
    grains at rest (held by the caller), with A3's mixing length held across the nodes ``held``
    (:func:`_still_air_start`): the residual of ``loops.flow_residual`` with that mixing length."""
    st = sim.state
    sim.module.steady_residual(*sim.args())  # for the drag Fd of the grains at rest on the nodes
    l = _held_length(sim, law, params, held, st.l)
    rho, nu, dz = sim.settings.fluid_density, sim.settings.viscosity, sim.dz
    g = np.diff(st.u) / dz
    tau = np.append(rho * (nu + l * l * np.abs(g)) * g, rho * sim.u_star**2)  # at z_{j+1/2}, j = 0 .. nz
    r = np.abs(np.diff(tau) / dz - st.Fd[1:])  # at the nodes 1 .. nz
    if sim.sp[SP_TOPFREE] != 0.0:
        r = r[:-1]
    return float(np.max(r)) * dz / (rho * sim.u_star**2)


def _still_air_start(sim, dt_s: float, residual: float) -> float | None:
    """The fallback of a steady march that has stalled (:func:`stalled`): march on with the mixing length held
    constant across the nodes where ``|u_j| < STILL_AIR u*`` (A3 with u_j = 0 there), until the steady residual with that hold
    (:func:`_held_residual`) is below the tolerance or another ``initial.max_time`` has passed; returns that
    pseudo-time [s] and sets ``sim.initial_note``, or None if it did not converge either. For the flow models
    whose stress is the mixing length's (``sim.params.newton``), whose residual this is.

    Why: inside a dense bed the winds of the nodes alternate in sign (the odd-even mode of docs/physics.md
    Sec. 16) and decay to round-off downwards. Where that mode crosses zero, A3's bracket
    ``1 - exp(-sqrt(|u_j| ...))`` has an infinite slope in ``u_j``: the march's fixed point is not attracting
    and the march, whatever its pseudo step, wanders about it. Measured on the sigma_phi = 0 bed of seed 4
    (``mixing-abs``): at Theta 0.04 a two-step cycle of 3e-5 m/s (6e-5 u*) above the bed surface with residual
    3.8e-5 rho_f u*^2/dz, at Theta 0.06 an orbit of 1.8e-4 m/s that never closes, both unchanged by pseudo
    steps of 0.5, 0.25 or 0.1 s and by under-relaxation. The nodes held there are inside the bed (the note
    says whether they all are: Phi above ``initial.bed_fraction``), where the wind is below 1e-5 u*: over the
    Theta 0.04 bed the start moves by 1.6e-5 of the wind from the cycle's.
    """
    init = sim.settings.initial
    st = sim.state
    law = sim.coupler.laws["mixing_length"]
    params = law.parameters()
    eps = STILL_AIR * sim.u_star
    check = max(1, int(round(0.05 / dt_s)))
    elapsed = 0.0
    held = _still_nodes(st.u, eps)
    if not held.any():
        return None  # no still air to hold: the fallback would be the stalled march itself
    while elapsed <= init.max_time:
        for _ in range(check):
            sim.module.spinup_flow(*sim.args(), dt_s, 1, True)
            held = _still_nodes(st.u, eps)
            _held_length(sim, law, params, held, st.l)
        elapsed += check * dt_s
        if _held_residual(sim, law, params, held) < init.tolerance:
            top = float(sim.z[np.flatnonzero(held)[-1]]) if held.any() else math.nan
            inside = bool(np.all(sim.volume_fraction()[held] > init.bed_fraction))
            sim.initial_note = (
                f"initial flow: the steady march stalled (momentum residual {residual:.2g} rho_f u*^2/dz > "
                f"{sim.settings.name_of('initial.tolerance')} = {init.tolerance:g} after {init.max_time:g} s of "
                f"pseudo-time); the start is the steady state with the mixing length held across the "
                f"{int(held.sum())} nodes where |u| < {STILL_AIR:g} u* (up to z = {top * 1e3:.3g} mm, "
                f"{'all' if inside else 'not all'} inside the bed; docs/physics.md Sec. 23)")
            return elapsed
    return None


def start_wind(sim):
    """Sec. 2.3 for ``sim``: the particle-free profile over a wall at z_b, then, for a flow that evolves, the
    wind spun up with the grains held (``steady`` or ``published``, see the module docstring). Sets the wind,
    the mixing length, ``z_bed``, ``spinup_time``, ``u_initial`` and the start's residual and bed drag."""
    init = sim.settings.initial
    flow = sim.coupler.laws["flow"]
    t0 = _time.perf_counter()
    sim.initial_note = None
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
