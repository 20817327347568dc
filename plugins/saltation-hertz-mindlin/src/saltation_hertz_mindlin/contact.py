"""Hertz normal force with restitution-calibrated damping; history-free Mindlin-type tangential damping.

Symbols (SI): overlap ``delta`` [m], its rate ``ddelta`` [m/s] (> 0 while
approaching), tangential slip ``vt`` [m/s], effective mass ``m*`` [kg] and
the engine's ``d_eff = d_i d_j/(d_i + d_j)`` [m], so that the effective
radius is ``R* = d_eff/2`` [m] for two spheres (``R_i R_j/(R_i + R_j)``) and
for a sphere on the floor (the engine passes ``d_eff = d_i``, ``R* = R_i``).

Equations (numbered as in this package's README):

(H1) effective moduli of two grains of the same material::

        E* = E / (2 (1 - nu^2))                 [Pa]
        G* = E / (4 (1 + nu) (2 - nu))          [Pa]

(H2) Hertz elastic force, with the contact radius ``a = sqrt(R* delta)`` [m]::

        f_el = (4/3) E* sqrt(R*) delta^(3/2) = (4/3) E* a delta          [N]

(H3) normal damping of the Tsuji type (coefficient growing as delta^(1/4))::

        f_n = f_el + alpha sqrt(m* K) delta^(1/4) ddelta,   K = (4/3) E* sqrt(R*)  [N/m^(3/2)]
            = f_el + alpha sqrt((4/3) m* E* a) ddelta                     [N]

    optionally clamped to ``f_n >= 0`` (``clamp_attractive``);

(H4) calibration: ``m* delta'' = -f_n`` depends on the impact speed ``v``
    only through the scales ``delta0 = (m* v^2/K)^(2/5)`` and ``t0 =
    delta0/v``; in ``x = delta/delta0``, ``tau = t/t0``,
    ``x'' = -x^(3/2) - alpha x^(1/4) x'``. With ``y = (4/5) x^(5/4)`` the
    phase-plane equation ``w dw/dx = -x^(3/2) - alpha x^(1/4) w`` (``w = x'``)
    becomes ``w dw/dy = -(5/4) y - alpha w``: the phase plane of a linear
    spring-dashpot with ``omega^2 = 5/4`` and damping ratio
    ``zeta = alpha/sqrt(5)``. The restitution (the speed at which the
    contact ends over the impact speed) is therefore exactly that of the
    linear oscillator and does not depend on ``v``::

        e = exp(-pi zeta / sqrt(1 - zeta^2))                      (contact ends at delta = 0)
        alpha = sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e)

    and, with the clamp (the contact ends where ``f_n`` reaches zero,
    ``theta* = pi - atan2(2 zeta sqrt(1 - zeta^2), 1 - 2 zeta^2)``)::

        e = exp(-zeta theta*/sqrt(1 - zeta^2)) |cos theta* - zeta sin theta*/sqrt(1 - zeta^2)|   (zeta < 1)

    (overdamped ``zeta > 1``: roots ``r1,2 = -omega (zeta -+ sqrt(zeta^2 - 1))``,
    ``s* = 2 ln(r2/r1)/(r1 - r2)``, ``e = |r1 e^(r1 s*) - r2 e^(r2 s*)|/(r1 - r2)``),
    inverted for ``zeta`` by bisection (Brent).

(H5) contact duration (overlap > 0) at impact speed ``v``: ``t_c = tau_c(alpha) t0``, where
    ``tau_c`` is integrated from (H4) (``tau_c(0) = 2 (5/4)^(2/5) (2/5) B(2/5, 1/2) = 3.2181``,
    i.e. the elastic ``t_c = 2.868 (m*^2/(R* E*^2 v))^(1/5)``).

(H6) tangential force, history-free: the dashpot of Mindlin's no-slip
    tangential stiffness ``S_t = 8 G* a`` [N/m] with damping ratio
    ``zeta_t``, capped by Coulomb friction::

        f_t = -eta_t vt,  eta_t = 2 zeta_t sqrt(m* S_t),   |f_t| <= mu f_n  (f_t = 0 while f_n <= 0)   [N]

    The engine keeps no per-contact tangential displacement, so Mindlin's
    elastic tangential spring ``-S_t xi`` is left out: a contact cannot
    hold static friction; it creeps at the slip where ``eta_t vt`` balances
    the load.

(H7) time step: tangent stiffness ``k = d f_el/d delta = 2 E* a`` and local
    damping ratio ``alpha/sqrt(6)``, at the largest elastic overlap
    ``delta_max = (5/4)^(2/5) delta0`` of an impact at ``reference_speed``::

        dt_n = (2/omega) (sqrt(1 + z^2) - z),  omega = sqrt(k/m*),  z = alpha/sqrt(6)
        dt_t = 2 / (3.5 eta_t / m*)        (slip relaxation of two equal spheres, I = m d^2/10)

    and the limit is the smaller of the two.
"""

from __future__ import annotations

import functools
import math

import attrs
import numba
import numpy as np
from saltation import ContactLaw
from saltation.laws.base import param

#: tau_c(0): the elastic Hertz contact duration in units of t0 = delta0/v (H5)
ELASTIC_TAU = 2.0 * 1.25**0.4 * 0.4 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)
#: the coefficient of t_c = C (m*^2/(R* E*^2 v))^(1/5) for an elastic Hertz contact: 2.868
ELASTIC_COEFFICIENT = ELASTIC_TAU * 0.75**0.4


@numba.njit(cache=True, inline="always", error_model="numpy")
def hertz_mindlin_kernel(p, delta, ddelta, vt, m_eff, d_eff):
    """(H2)-(H3) normal and (H6) tangential force [N] of one contact.

    p = (E [Pa], nu, e, mu, zeta_t, reference speed [m/s], clamp 0/1,  E* [Pa], alpha, 8 G* [Pa]).
    """
    d = max(delta, 0.0)
    a = math.sqrt(0.5 * d_eff * d)  # contact radius sqrt(R* delta) [m]
    fn = 4.0 / 3.0 * p[7] * a * d + p[8] * math.sqrt(4.0 / 3.0 * m_eff * p[7] * a) * ddelta
    if p[6] != 0.0:
        fn = max(fn, 0.0)
    eta_t = 2.0 * p[4] * math.sqrt(m_eff * p[9] * a)
    cap = p[3] * fn if fn > 0.0 else 0.0
    ft = min(max(-eta_t * vt, -cap), cap)
    return fn, ft


def effective_moduli(youngs_modulus: float, poisson_ratio: float) -> tuple[float, float]:
    """(H1): ``(E*, G*)`` [Pa] of a contact between two grains of the same material."""
    E, nu = youngs_modulus, poisson_ratio
    return E / (2.0 * (1.0 - nu * nu)), E / (4.0 * (1.0 + nu) * (2.0 - nu))


def restitution_of_damping_ratio(zeta: float, clamp: bool) -> float:
    """(H4): restitution of the linear oscillator with damping ratio ``zeta`` (equal to the Hertz one)."""
    if zeta <= 0.0:
        return 1.0
    if not clamp:
        return math.exp(-math.pi * zeta / math.sqrt(1.0 - zeta * zeta)) if zeta < 1.0 else 0.0
    if zeta < 1.0:
        sq = math.sqrt(1.0 - zeta * zeta)
        theta = math.pi - math.atan2(2.0 * zeta * sq, 1.0 - 2.0 * zeta * zeta)
        return math.exp(-zeta * theta / sq) * abs(math.cos(theta) - zeta / sq * math.sin(theta))
    if zeta == 1.0:
        return math.exp(-2.0)
    omega = math.sqrt(1.25)
    root = math.sqrt(zeta * zeta - 1.0)
    r1, r2 = -omega * (zeta - root), -omega * (zeta + root)
    s = 2.0 * math.log(r2 / r1) / (r1 - r2)
    return abs(r1 * math.exp(r1 * s) - r2 * math.exp(r2 * s)) / (r1 - r2)


@functools.lru_cache(maxsize=256)
def damping_coefficient(restitution: float, clamp: bool) -> float:
    """(H4): the dimensionless ``alpha`` of (H3) that gives ``restitution`` (0 < e <= 1)."""
    e = float(restitution)
    if not 0.0 < e <= 1.0:
        raise ValueError(f"restitution {e!r} outside (0, 1]")
    if e == 1.0:
        return 0.0
    if not clamp:
        ln = math.log(e)
        return math.sqrt(5.0) * (-ln) / math.sqrt(math.pi**2 + ln * ln)
    from scipy.optimize import brentq

    hi = 1.0
    while restitution_of_damping_ratio(hi, True) > e:
        hi *= 2.0
    zeta = brentq(lambda z: restitution_of_damping_ratio(z, True) - e, 0.0, hi, xtol=1e-15, rtol=1e-14)
    return math.sqrt(5.0) * zeta


@functools.lru_cache(maxsize=256)
def scaled_collision(alpha: float, clamp: bool) -> tuple[float, float]:
    """Integrate (H4) ``x'' = -x^(3/2) - alpha x^(1/4) x'`` from ``x = 0, x' = 1``: ``(tau_c, e)``.

    ``tau_c`` is the duration of the overlap (x > 0) in units of t0, ``e``
    the speed when it ends. scipy DOP853 at rtol 1e-12; the start is taken
    at ``tau = 1e-9`` on the line ``x = tau`` (error O(1e-9^(9/4))).
    """
    from scipy.integrate import solve_ivp

    def rhs(t, y):
        x = max(y[0], 0.0)
        f = x**1.5 + alpha * x**0.25 * y[1]
        if clamp:
            f = max(f, 0.0)
        return [y[1], -f]

    def ends(t, y):
        return y[0]

    ends.terminal = True
    ends.direction = -1
    t0 = 1e-9
    sol = solve_ivp(rhs, (t0, 1e3), [t0, 1.0], method="DOP853", rtol=1e-12, atol=1e-15, events=ends)
    if not sol.t_events[0].size:  # pragma: no cover - the grains stick (overdamped without clamp)
        return math.inf, 0.0
    return float(sol.t_events[0][0]), float(-sol.y_events[0][0][1])


@attrs.frozen
class HertzMindlin(ContactLaw):
    """Hertz normal force with a restitution-calibrated Tsuji-type damping; history-free Mindlin-type
    tangential damping capped by Coulomb friction (README: Eq. H1-H7)."""

    name = "hertz-mindlin"
    stiffness_parameter = "youngs_modulus"
    kernel = hertz_mindlin_kernel

    youngs_modulus: float = param("1 MPa", "[mass]/[length]/[time]^2",
                                  "Young's modulus E of the grains (softened: quartz is ~70 GPa)", minimum=0.0,
                                  exclusive_minimum=True)
    poisson_ratio: float = param(0.25, None, "Poisson ratio nu of the grains", minimum=0.0, maximum=0.5)
    restitution: float = param(0.86, None, "normal restitution e of a binary collision (any impact speed)",
                               minimum=0.0, exclusive_minimum=True, maximum=1.0)
    friction: float = param(0.5, None, "Coulomb cap |ft| <= mu fn (inf: no cap)", minimum=0.0)
    tangential_damping_ratio: float = param(0.5, None, "damping ratio zeta_t of the tangential dashpot on "
                                            "Mindlin's stiffness 8 G* sqrt(R* delta)", minimum=0.0)
    reference_speed: float = param("5 m/s", "[length]/[time]",
                                   "impact speed at which collision_time and the time-step limit are quoted",
                                   minimum=0.0, exclusive_minimum=True)
    clamp_attractive: bool = param(False, None, "clamp the attractive tail of the normal damping to zero "
                                   "(the contact then ends where fn = 0)")

    # -- kernel parameters ------------------------------------------------------------------
    def moduli(self) -> tuple[float, float]:
        """``(E*, G*)`` [Pa] (H1)."""
        return effective_moduli(self.youngs_modulus, self.poisson_ratio)

    @property
    def alpha(self) -> float:
        """The damping coefficient of (H3) for ``restitution`` (H4)."""
        return damping_coefficient(self.restitution, bool(self.clamp_attractive))

    def parameters(self) -> np.ndarray:
        """The fields, then the derived ``E*`` [Pa], ``alpha`` [-] and ``8 G*`` [Pa]."""
        e_star, g_star = self.moduli()
        return np.concatenate([super().parameters(), [e_star, self.alpha, 8.0 * g_star]])

    # -- closed forms -------------------------------------------------------------------------
    def scales(self, m_eff: float, d_eff: float, speed: float | None = None) -> tuple[float, float]:
        """``(delta0 [m], t0 [s])`` of (H4) for an impact at ``speed`` (default ``reference_speed``)."""
        v = self.reference_speed if speed is None else float(speed)
        e_star, _ = self.moduli()
        K = 4.0 / 3.0 * e_star * math.sqrt(0.5 * d_eff)
        delta0 = (m_eff * v * v / K) ** 0.4
        return delta0, delta0 / v

    def collision_time(self, m_eff, d_eff, speed: float | None = None):
        """(H5): duration [s] of the overlap of a binary collision at ``speed`` [m/s] (default
        ``reference_speed``); ``d_eff = d_i d_j/(d_i + d_j)`` [m]."""
        _, t0 = self.scales(m_eff, d_eff, speed)
        return scaled_collision(self.alpha, bool(self.clamp_attractive))[0] * t0

    def elastic_collision_time(self, m_eff, d_eff, speed: float | None = None):
        """Hertz's undamped duration ``2.868 (m*^2/(R* E*^2 v))^(1/5)`` [s] (the limit e -> 1 of (H5))."""
        v = self.reference_speed if speed is None else float(speed)
        e_star, _ = self.moduli()
        return ELASTIC_COEFFICIENT * (m_eff**2 / (0.5 * d_eff * e_star**2 * v)) ** 0.2

    def restitution_coefficient(self, m_eff=0.0, d_eff=0.0):
        """(H4): the normal restitution of a binary collision, the same at every impact speed and size."""
        return float(self.restitution)

    def max_overlap(self, m_eff, d_eff, speed: float | None = None):
        """Largest overlap [m] of an elastic impact at ``speed``: ``(5/4)^(2/5) delta0`` (damping lowers it)."""
        return 1.25**0.4 * self.scales(m_eff, d_eff, speed)[0]

    def stability_limit(self, m_eff, d_eff, speed: float | None = None):
        """(H7): the explicit limit [s] at the largest overlap of an impact at ``speed``."""
        e_star, g_star = self.moduli()
        a = math.sqrt(0.5 * d_eff * self.max_overlap(m_eff, d_eff, speed))
        omega = math.sqrt(2.0 * e_star * a / m_eff)
        z = self.alpha / math.sqrt(6.0)
        limit = (2.0 / omega) * (math.sqrt(1.0 + z * z) - z)
        eta_t = 2.0 * self.tangential_damping_ratio * math.sqrt(m_eff * 8.0 * g_star * a)
        if eta_t > 0.0:
            limit = min(limit, 2.0 / (3.5 * eta_t / m_eff))
        return limit
