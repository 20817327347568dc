"""The loops a turbulence model adds to the compiled step (docs/physics.md, section 26; docs/architecture.md).

A composition that names a turbulence model (``flow.turbulence``, a law of
:mod:`saltation.laws.turbulence`) fills the optional kernel slot
``turbulence``. The code generator then appends this module's source, without
its ``# <template>`` block, to the source of :mod:`saltation.kernels.loops`,
before the footer; the definitions here replace those of the template in the
generated module before numba compiles anything:

- :func:`_slip` is the template's slip velocity of the drag (used by the
  drag loop and by the fused passes) with the grain's
  fluctuation ``(u', w')`` (rows ``TURBULENCE_U``, ``TURBULENCE_W``) added
  to the mean wind in the drag: ``f = drag(u(z) + u' - v_x, w' - v_z)``.
  Its ``FDX`` and ``FDA`` are that drag, so Eq. 9-12 take from the wind, as
  its mean over the flow step, exactly the momentum the fluctuating drag
  gives the grains;
- :func:`turbulence_update`, every ``flow.update_interval`` DEM steps (right
  after the flow update with a dynamic flow; also with a frozen one), gives
  every mobile grain its fluctuation for the next interval (the law's kernel,
  fed by :func:`fluctuation`);
- :data:`STAGE_KINDS` replaces the force stage of
  :mod:`saltation.kernels.integrators` by one that also calls
  :func:`turbulence_update`.

A composition without the slot never sees this module: its generated
source, and so its key, are what they were before the option existed.

The parameters of the turbulence model are the slot's own array ``tp`` of the
step's argument list, ``tp = law.step_parameters(env)`` =
``law.kernel_parameters(grains.seed)`` (``Coupler.parameter_arrays``).
"""

import math

import numba
from numba import prange

from saltation.kernels.integrators import HELD_DRAG
from saltation.kernels.integrators import STAGE_KINDS as _BASE_STAGES
from saltation.kernels.layout import D, FDA, FDX, FX, FZ, ID, M, TQ, VX, VZ, Z
from saltation.kernels.params import SP_DZ, SP_NZ, SP_USTAR, SP_ZTOP
from saltation.kernels.rng import gaussian_pair, stream_key

# <template>
# Names the generated module defines before this source (the template kernels/loops.py with its flags set,
# and the rows of the composition's layout in the footer). Imported here only so that this module compiles
# on its own, with the template's flags and the built-in laws; the code generator leaves these lines out.
from saltation.kernels.layout import GrainLayout
from saltation.kernels.loops import CACHE, FLOW_KIND, HAS_DRAG, PARALLEL, _wind_at, drag_kernel  # noqa: F401
from saltation.laws.turbulence import LangevinTurbulence
from saltation.laws.turbulence import langevin_kernel as turbulence_kernel

_ROWS = GrainLayout.of_laws({"turbulence": LangevinTurbulence}).extra_rows()
TURBULENCE_U = _ROWS["TURBULENCE_U"]
TURBULENCE_W = _ROWS["TURBULENCE_W"]
TURBULENCE_UN = _ROWS["TURBULENCE_UN"]
TURBULENCE_WN = _ROWS["TURBULENCE_WN"]
TURBULENCE_UG = _ROWS["TURBULENCE_UG"]
TURBULENCE_WG = _ROWS["TURBULENCE_WG"]
# </template>

#: the smallest slip [m/s] of the drag response time tau_p = m |s| / |f(|s|)| (a grain moving with the wind)
SLIP_MIN = 1e-6

#: the force stage of a composition with a turbulence model: the template's, then the update of the
#: fluctuations every flow.update_interval steps (after the flow update, from the new wind), and with sleeping
#: grains the drag of the held grains again, with their new fluctuations
STAGE_KINDS = {
    "force": _BASE_STAGES["force"][: -len(HELD_DRAG)] + (
        "if FLOW_KIND != 0 and step % every == 0:",
        "    turbulence_update(G, nm, u, l, sp, dp, tp, step, every * dt)",
        # sleeping grains: a held grain's drag with its new fluctuation (which can wake it), once per update
        *HELD_DRAG,
    ),
}


@numba.njit(cache=CACHE, error_model="numpy", inline="always")
def _wind_on_grid(u, z, dz, nz):
    """The wind [m/s] at height ``z``, linear between the nodes, zero at and below z = 0, the top node's above."""
    if z <= 0.0:
        return 0.0
    s = z / dz
    j = int(s)
    if j >= nz:
        return u[nz]
    w = s - j
    return (1.0 - w) * u[j] + w * u[j + 1]


@numba.njit(cache=CACHE, error_model="numpy", inline="always")
def _eddy_velocity(u, l, j, dz, nz):
    """``ul`` [m/s] at the half node ``z_{j+1/2}`` (Eq. T1): ``|u(z + l/2) - u(z - l/2)|``, the wind's difference
    across an eddy of the mixing length's size (Prandtl's velocity scale), over ``l`` scaled from what lies
    above z = 0. It is ``l |du/dz|`` where the wind is straight over ``l`` (the viscous sublayer, any ``l``
    below dz), ``u_*`` to 1.4 % in the log layer, and it does not see the kinks of one or two grid cells that
    the drag of a layer of grains puts in the resolved wind."""
    lj = l[j]
    if not lj > 0.0:
        return 0.0
    zh = (j + 0.5) * dz
    a = zh - 0.5 * lj
    if a < 0.0:
        a = 0.0
    b = zh + 0.5 * lj
    return abs(_wind_on_grid(u, b, dz, nz) - _wind_on_grid(u, a, dz, nz)) * lj / (b - a)


@numba.njit(cache=CACHE, error_model="numpy", inline="always")
def _velocity_scale(u, l, z, dz, nz):
    """``(ul, dul/dz, l)`` at height ``z``: the eddy velocity of :func:`_eddy_velocity` on the half nodes,
    linear between them and to zero at z = 0, held above the top half node; its derivative [1/s] and the
    mixing length [m] alike."""
    s = z / dz - 0.5
    if s < 0.0:
        f = z / (0.5 * dz)
        c = _eddy_velocity(u, l, 0, dz, nz)
        return c * f, c / (0.5 * dz), l[0] * f
    j = int(s)
    if j >= nz - 1:
        return _eddy_velocity(u, l, nz - 1, dz, nz), 0.0, l[nz - 1]
    w = s - j
    a = _eddy_velocity(u, l, j, dz, nz)
    b = _eddy_velocity(u, l, j + 1, dz, nz)
    return (1.0 - w) * a + w * b, (b - a) / dz, (1.0 - w) * l[j] + w * l[j + 1]


@numba.njit(cache=CACHE, error_model="numpy", inline="always")
def fluctuation(tp, dp, key, h, u, l, dz, nz, ztop, floor, ceiling, z, vx, vz, d, m, gid, uf, wf, ug, wg, un, wn):
    """One grain's update over ``h`` [s]: ``(un, wn, u', w', ug, wg)``.

    ``tp`` the turbulence parameters, ``dp`` the drag law's, ``key`` the step's random key
    (:func:`saltation.kernels.rng.stream_key`), ``u, l`` the wind and mixing length on the grid, ``floor``
    the cutoff and ``ceiling`` the cap of the eddy velocity [m/s]; then the grain: height, velocity,
    diameter, mass, index in the user's order ``gid``, the fluctuation ``uf, wf`` its drag saw over the last ``h``, the part of it the grain follows ``ug, wg``
    and the law's state ``un, wn``.

    The drag response time is the secant ``tau_p = m |s| / |f(|s|)|`` at the slip ``s`` of the drag;
    ``(ug, wg)`` is ``(uf, wf)`` filtered by it over ``h`` (exact for the held fluctuation), and the drift
    through the eddies that the crossing-trajectories effect sees is ``(u(z) + ug - v_x, wg - v_z)``: the
    settling velocity of a grain that follows the wind, the slip of one that does not, and not the lag of
    a grain behind the eddies it follows. A grain outside ``0 < z <= ztop`` or where ``l |du/dz| <= floor``
    (inside the bed) gets zeros and draws no number.
    """
    if not (z > 0.0 and z <= ztop):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    ul, dul, lm = _velocity_scale(u, l, z, dz, nz)
    if not ul > floor:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    if ul > ceiling:
        ul = ceiling
        dul = 0.0
    U = _wind_at(u, z, dz, nz, ztop)
    sx = U + uf - vx
    sz = wf - vz
    s = math.sqrt(sx * sx + sz * sz)
    if s < SLIP_MIN:
        s = SLIP_MIN
    fd, _ = drag_kernel(dp, s, 0.0, d)
    tau = m * s / fd if fd > 0.0 else math.inf
    r = math.exp(-h / tau)
    ug = uf + (ug - uf) * r
    wg = wf + (wg - wf) * r
    xi_u, xi_w = gaussian_pair(key, gid)
    un, wn, uf, wf = turbulence_kernel(tp, h, ul, dul, lm, U + ug - vx, wg - vz, tau, un, wn, xi_u, xi_w)
    return un, wn, uf, wf, ug, wg


@numba.njit(cache=CACHE, error_model="numpy")
def active_from(u, l, dz, nz, floor):
    """The height [m] below which no grain sees a fluctuation: ``(j - 1/2) dz`` for the lowest half node ``j``
    whose eddy velocity exceeds ``floor`` (below it both neighbouring half nodes are at most ``floor``, so
    :func:`fluctuation` would give zeros). A few cells of work: the bed's depth."""
    for j in range(nz):
        if _eddy_velocity(u, l, j, dz, nz) > floor:
            return (j - 0.5) * dz
    return math.inf


@numba.njit(cache=CACHE, error_model="numpy", parallel=PARALLEL)
def turbulence_update(G, nm, u, l, sp, dp, tp, step, h):
    """The fluctuation of every mobile grain for the next ``h`` [s] (rows TURBULENCE_*), random numbers keyed
    by (grains.seed, the law's seed, ``step``, row ID): the same for a grain whatever the grain order and the
    thread count. Grains in the bed (below :func:`active_from`) cost one comparison."""
    key = stream_key(tp[0], tp[1], step)
    dz = sp[SP_DZ]
    nz = int(sp[SP_NZ])
    ztop = sp[SP_ZTOP]
    floor = tp[2] * sp[SP_USTAR]
    ceiling = tp[3] * sp[SP_USTAR]
    zlow = active_from(u, l, dz, nz, floor)
    for i in prange(nm):
        if G[Z, i] < zlow:
            if G[TURBULENCE_UN, i] != 0.0 or G[TURBULENCE_WN, i] != 0.0:  # zero already, unless just buried
                G[TURBULENCE_UN, i] = 0.0
                G[TURBULENCE_WN, i] = 0.0
                G[TURBULENCE_U, i] = 0.0
                G[TURBULENCE_W, i] = 0.0
                G[TURBULENCE_UG, i] = 0.0
                G[TURBULENCE_WG, i] = 0.0
            continue
        un, wn, uf, wf, ug, wg = fluctuation(tp, dp, key, h, u, l, dz, nz, ztop, floor, ceiling, G[Z, i], G[VX, i],
                                             G[VZ, i], G[D, i], G[M, i], G[ID, i], G[TURBULENCE_U, i],
                                             G[TURBULENCE_W, i], G[TURBULENCE_UG, i], G[TURBULENCE_WG, i],
                                             G[TURBULENCE_UN, i], G[TURBULENCE_WN, i])
        G[TURBULENCE_UN, i] = un
        G[TURBULENCE_WN, i] = wn
        G[TURBULENCE_U, i] = uf
        G[TURBULENCE_W, i] = wf
        G[TURBULENCE_UG, i] = ug
        G[TURBULENCE_WG, i] = wg


@numba.njit(cache=CACHE, error_model="numpy", inline="always")
def _slip(G, i, ui):
    """The template's slip (Eq. 3) with the grain's fluctuation in the wind: ``(u + u' - v_x, w' - v_z)`` [m/s].

    The drag loop records this drag in ``FDX``/``FDA``, so the wind loses (Eq. 9-12) what the grains gain. Fixed
    grains have no fluctuation (their rows stay zero).
    """
    return ui + G[TURBULENCE_U, i] - G[VX, i], G[TURBULENCE_W, i] - G[VZ, i]
