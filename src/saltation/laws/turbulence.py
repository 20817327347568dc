"""Turbulent fluctuations of the wind seen by the grains (beyond the paper; docs/physics.md, section 26).

The paper's flow model (Eq. 6-8) resolves only the mean wind u(z). The
eddies it does not resolve would move the grains about, a dispersion that
the paper (Sec. 4) suggests could make a size-selective diffusive flux. A
turbulence model gives each grain a fluctuating wind ``(u', w')`` that is
added to the mean wind in the drag (Eq. 3): the grain feels the drag of the
slip ``(u + u' - v_x, w' - v_z)``, and the wind loses that same drag
(Eq. 9-12), so momentum stays accounted for.

Kernel signature (numba ``njit``, SI floats)::

    un, wn, uf, wf = kernel(p, h, ul, dul, lm, sx, sz, tau_p, un, wn, xi_u, xi_w)

advances the grain's state over one update of ``h`` [s] and returns it:
``un, wn`` [1] are the fluctuations in units of their standard deviations
(the state the law keeps per grain), ``uf, wf`` [m/s] the fluctuations the
drag sees until the next update. The engine passes the local flow at the
grain's centre, ``ul = l |du/dz|`` [m/s] (the friction velocity of the
eddy stress of Eq. 7, ``u_*`` in the log layer), its height derivative
``dul`` [1/s] and the mixing length ``lm`` [m] (``ul`` capped at
``ceiling u_*``, with ``dul = 0`` where capped); the grain's drift through
the eddies ``(sx, sz)`` [m/s] (the mean wind plus the part of the
fluctuation the grain follows, minus its velocity: the settling velocity of
a small grain, the slip of a saltating one); the grain's drag response time
``tau_p`` [s] (``m |s| / |f_drag(|s|)|`` at the slip ``s`` the drag sees,
from the scene's drag law); and two independent standard normal numbers ``xi_u, xi_w``
(``kernels.rng``: keyed by seed, step and grain, so the same scene gives
the same numbers whatever the grain order and the thread count). ``p =
law.kernel_parameters(scene_seed)``: (scene seed, law seed, cutoff,
ceiling, then the law's own parameters). The engine calls the kernel only where ``ul >
cutoff u_*``: grains buried in the bed (no wind, no mixing length) and
grains above the flow grid see no fluctuation.

The laws declare their per-grain state through the interface
(:attr:`TurbulenceModel.grain_state`: rows ``TURBULENCE_U``,
``TURBULENCE_W``, ``TURBULENCE_UN``, ``TURBULENCE_WN``), so the rows exist
only in scenes that name a turbulence model; ``"none"`` (the default)
compiles nothing in.

Example
-------
>>> law = LangevinTurbulence()
>>> [round(float(x), 3) for x in law.kernel_parameters(7)[:4]], law.lagrangian_time(0.05, 0.4) > 0.0
([7.0, 0.0, 0.01, 1.0], True)
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import attrs
import numba
import numpy as np

from .base import GrainField, Law, param

#: the per-grain state of every turbulence model (the engine's loops read and write these rows)
GRAIN_STATE = (
    GrainField("u", "m/s", "horizontal fluctuation u' of the wind the drag sees (until the next update)"),
    GrainField("w", "m/s", "vertical fluctuation w' of the wind the drag sees (until the next update)"),
    GrainField("un", "1", "u' in units of sigma_u: the state of the stochastic model"),
    GrainField("wn", "1", "w' in units of sigma_w: the state of the stochastic model"),
    GrainField("ug", "m/s", "the part of u' the grain follows: u' filtered by the grain's drag response time"),
    GrainField("wg", "m/s", "the part of w' the grain follows: w' filtered by the grain's drag response time"),
)


#: parameters the engine reads (through kernel_parameters' head), not the kernel
ENGINE_PARAMETERS = ("seed", "cutoff", "ceiling")


@attrs.frozen
class TurbulenceModel(Law, abc.ABC):
    """Interface: the turbulent fluctuation of the wind seen by each grain (added to the mean wind in the drag).

    An implementation sets ``name`` and a top-level numba ``kernel`` of the
    signature in the module docstring; it may declare the parameters
    ``seed`` (int), ``cutoff`` and ``ceiling`` (fractions of u_*), which the
    engine reads through :meth:`kernel_parameters`. ``kernel = None`` (``NoTurbulence``)
    compiles nothing in.
    """

    kernel = None
    grain_state: ClassVar[tuple] = GRAIN_STATE

    def kernel_parameters(self, scene_seed: int = 0) -> np.ndarray:
        """``(scene seed, law seed, cutoff, ceiling, *own parameters)``: the array the kernel and the engine read."""
        head = [float(scene_seed), float(getattr(self, "seed", 0)), float(getattr(self, "cutoff", 0.0)),
                float(getattr(self, "ceiling", math.inf))]
        own = [float(getattr(self, f.name)) for f in self.parameter_fields() if f.name not in ENGINE_PARAMETERS]
        return np.array(head + own, dtype=np.float64)

    def step_parameters(self, env) -> np.ndarray:
        return self.kernel_parameters(env.seed)

    def evaluate(self, h, ul, dul, lm, sx, sz, tau_p, un, wn, xi_u, xi_w, scene_seed=0):
        """Plain-Python evaluation (the kernel's source run by the interpreter)."""
        return type(self).kernel.py_func(self.kernel_parameters(scene_seed), h, ul, dul, lm, sx, sz, tau_p, un, wn,
                                         xi_u, xi_w)


@attrs.frozen
class NoTurbulence(TurbulenceModel):
    """No fluctuations: the grains feel the mean wind of the flow model only (the paper's model; compiles nothing)."""

    name = "none"
    kernel = None
    grain_state = ()


@numba.njit(cache=True, error_model="numpy")
def langevin_kernel(p, h, ul, dul, lm, sx, sz, tau_p, un, wn, xi_u, xi_w):
    """One exact Ornstein-Uhlenbeck step of the normalised fluctuations (docs/physics.md, Eq. T1-T8).

    ``sigma_u = c_u ul``, ``sigma_w = c_w ul`` (T1); ``T_w = lm / (c_w^2 Sc ul)`` so that
    ``sigma_w^2 T_w = l ul / Sc`` is the eddy viscosity of Eq. 7 over Sc (T2), ``T_u = (c_u/c_w)^2 T_w``
    (one C0 eps for both components, T3); crossing trajectories (Csanady 1963) reduce them with the drift
    ``s`` (T4): ``T_pw = T_w / sqrt(1 + beta^2 (s_z^2 + 4 s_x^2)/sigma_w^2)``, and the same for u with the
    components exchanged. Then, with ``a = exp(-h/T)`` (T5, T6),

    ``un <- a_u un + sqrt(1 - a_u^2) xi_u``,
    ``wn <- a_w wn + alpha c_w dul T_pw (1 - a_w) + sqrt(1 - a_w^2) xi_w``,

    the middle term Thomson's (1987) drift correction in normalised form, ``d sigma_w/dz``, weighted by
    ``alpha = T_pw / (T_pw + tau_p)``, the regression of the grain's vertical velocity on the velocity it
    sees (T7: 1 for a tracer, 0 for a grain that does not follow the wind). A grain whose state is zero
    (the start of a run, or a grain just out of the bed, where the engine zeroes it) starts from the
    Eulerian distribution, ``un = xi_u``, ``wn = xi_w`` (T8). Returns
    ``(un, wn, sigma_u un, sigma_w wn)``. p = (scene seed, seed, cutoff, ceiling, c_u, c_w, Sc, beta, drift).
    """
    cu = p[4]
    cw = p[5]
    sc = p[6]
    beta = p[7]
    drift = p[8]
    su = cu * ul
    sw = cw * ul
    tw = lm / (cw * cw * sc * ul)
    tu = (cu * cu) / (cw * cw) * tw
    b2 = beta * beta
    tpw = tw / math.sqrt(1.0 + b2 * (sz * sz + 4.0 * sx * sx) / (sw * sw))
    tpu = tu / math.sqrt(1.0 + b2 * (sx * sx + 4.0 * sz * sz) / (su * su))
    alpha = tpw / (tpw + tau_p)
    mean_w = drift * alpha * cw * dul * tpw  # what wn relaxes to at fixed height (Thomson's term times T_pw)
    if un == 0.0 and wn == 0.0:
        # a grain entering the turbulence (the start, or leaving the bed): the fluid velocity at a point,
        # Gaussian with the local variances (for a tracer this is also the well-mixed state's distribution)
        un = xi_u
        wn = xi_w
    else:
        xu = h / tpu
        xw = h / tpw
        un = math.exp(-xu) * un + math.sqrt(-math.expm1(-2.0 * xu)) * xi_u
        wn = math.exp(-xw) * (wn - mean_w) + mean_w + math.sqrt(-math.expm1(-2.0 * xw)) * xi_w
    return un, wn, su * un, sw * wn


@attrs.frozen
class LangevinTurbulence(TurbulenceModel):
    """A Lagrangian stochastic (Langevin) model of u', w' from the mixing-length flow (Thomson 1987; Csanady 1963).

    The velocity scale is the local friction velocity of the eddy stress,
    ``l |du/dz|`` (``u_*`` in the log layer); the variances are the
    surface-layer ratios ``sigma_u = 2.4``, ``sigma_w = 1.25`` times it
    (Panofsky & Dutton 1984); the Lagrangian time makes the tracer
    diffusivity the eddy viscosity of Eq. 7 over a Schmidt number; heavy
    grains decorrelate faster (crossing trajectories); Thomson's drift
    correction keeps tracers well mixed. docs/physics.md, section 26.
    """

    name = "langevin"
    kernel = langevin_kernel

    seed: int = param(0, None, "seed of the random stream, combined with grains.seed (same seeds, same numbers)",
                      minimum=0, integer=True)
    cutoff: float = param(0.01, None, "grains where l |du/dz| is below this fraction of u_* see no fluctuation "
                          "(the bed); 0: every grain below the top of the flow grid", minimum=0.0)
    ceiling: float = param(1.0, None, "l |du/dz| is capped at this multiple of u_* (the eddy stress of the steady "
                           "boundary layer is at most rho_f u_*^2); inf: no cap", minimum=0.0, exclusive_minimum=True)
    sigma_u: float = param(2.4, None, "sigma_u / (l |du/dz|): sigma_u/u_* of the neutral surface layer "
                           "(Panofsky & Dutton 1984)", minimum=0.0, exclusive_minimum=True)
    sigma_w: float = param(1.25, None, "sigma_w / (l |du/dz|): sigma_w/u_* of the neutral surface layer "
                           "(Panofsky & Dutton 1984)", minimum=0.0, exclusive_minimum=True)
    schmidt: float = param(1.0, None, "turbulent Schmidt number Sc: a tracer's eddy diffusivity is the eddy viscosity "
                           "l^2 |du/dz| over Sc", minimum=0.0, exclusive_minimum=True)
    crossing: float = param(1.0, None, "beta of the crossing-trajectories reduction of the Lagrangian time "
                            "(Csanady 1963; 0 switches it off)", minimum=0.0)
    drift_correction: bool = param(True, None, "Thomson's (1987) drift correction (false only to show what it does: "
                                   "tracers then gather where sigma_w is small)")

    def lagrangian_time(self, z: float, u_star: float, kappa: float = 0.41) -> float:
        """T_L,w [s] of a tracer in the log layer, ``kappa z / (c_w^2 Sc u_*)`` (Eq. T2 with l = kappa z)."""
        return kappa * z / (self.sigma_w**2 * self.schmidt * u_star)

    def rouse_beta(self, w_s: float, u_star: float) -> float:
        """The ratio of a settling grain's eddy diffusivity to that of momentum in the log layer (Eq. T9):
        ``1 / (Sc sqrt(1 + beta^2 w_s^2 / sigma_w^2))``, ``sigma_w = c_w u_*`` (a grain that follows the wind
        but falls through the eddies at w_s)."""
        return 1.0 / (self.schmidt * math.sqrt(1.0 + (self.crossing * w_s / (self.sigma_w * u_star)) ** 2))

