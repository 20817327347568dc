"""Grain–grain and grain–floor contact forces (Sec. 2.2; Luding 1998).

Geometry is computed once by the engine (:func:`saltation.kernels.loops._pair`): for a
pair (i, j) the unit normal ``n = (r_i - r_j)/|r_i - r_j|`` points from j to
i, the overlap is ``delta = (d_i + d_j)/2 - |r_i - r_j|`` [m], its rate
``ddelta = -(v_i - v_j).n`` [m/s] is positive while the grains approach, and
the tangential slip of the contact point is ``vt = (v_i - v_j).t + (d_i w_i +
d_j w_j)/2`` [m/s] with ``t = (-n_z, n_x)`` and ``w`` the angular velocity
about y [rad/s]. The law turns these into a normal force ``fn`` (along
``+n`` on grain i, repulsive when positive) and a tangential force ``ft``
(along ``+t`` on grain i); grain j receives the opposite force, and both
grains the torque ``+d/2 * ft`` (Eq. 2). With this convention a grain
sliding in +x over a fixed row is spun up to positive w, i.e. towards rolling.

Kernel signature (numba ``njit``, SI floats)::

    fn, ft = kernel(p, delta, ddelta, vt, m_eff, d_eff)

``p`` is ``law.parameters()``; ``m_eff = m_i m_j / (m_i + m_j)`` [kg] (the
mobile grain's mass against a fixed grain or the floor) and ``d_eff = d_i
d_j / (d_i + d_j)`` [m] are given for laws that need them (Hertz, mass-scaled
damping).
"""

from __future__ import annotations

import abc
import math
from typing import ClassVar

import attrs
import numba
import numpy as np

from .base import Law, param


@attrs.frozen
class ContactLaw(Law, abc.ABC):
    """Interface: normal and tangential contact force from the contact geometry.

    ``stiffness_parameter`` (class attribute): the parameter that makes the contact stiffer, named in the
    advice of a run whose grains pass through each other (None: the law has no single one).
    """

    stiffness_parameter: ClassVar[str | None] = None

    kernel = None  # a numba-compiled function with the signature in the module docstring

    def evaluate(self, delta, ddelta, vt, m_eff, d_eff):
        """Plain-Python evaluation (the kernel's source run by the interpreter)."""
        return type(self).kernel.py_func(self.parameters(), delta, ddelta, vt, m_eff, d_eff)

    @abc.abstractmethod
    def collision_time(self, m_eff: float, d_eff: float) -> float:
        """Duration [s] of a binary collision at this effective mass (sets the time step)."""

    @abc.abstractmethod
    def stability_limit(self, m_eff: float, d_eff: float) -> float:
        """Largest stable explicit time step [s] for a contact of this effective mass."""


def _explicit_limit(w0: float, zeta: float, nu_t: float, m_eff: float) -> float:
    """Largest stable explicit time step [s] of a spring–dashpot contact: the central-difference limit of the
    damped oscillator ``(2/w0)(sqrt(1+zeta^2)-zeta)`` (``w0`` [rad/s], ``zeta`` [-]) and, with a tangential damping
    ``nu_t`` [kg/s], the explicit limit ``2 / rate`` of the tangential slip, which for two equal grains
    (``I = m d^2/10``) relaxes at ``rate = 3.5 nu_t / m_eff`` (``m_eff`` [kg])."""
    limit = (2.0 / w0) * (math.sqrt(1.0 + zeta * zeta) - zeta)
    if nu_t > 0.0:
        limit = min(limit, 2.0 / (3.5 * nu_t / m_eff))
    return limit


@numba.njit(cache=True, inline="always", error_model="numpy")
def _clamped_and_capped(p, fn, vt):
    """The normal force ``fn`` [N] clamped at zero when ``p[4]`` (clamp_attractive) is set, and the viscous
    tangential force ``-p[2] vt`` [N] capped at ``p[3] max(fn, 0)`` (or at ``p[5]`` while ``fn <= 0``): the part
    the spring–dashpot laws share, ``p = (k, *, nu_t, mu, clamp_attractive, cap without normal force)``."""
    if p[4] != 0.0:
        fn = max(fn, 0.0)
    cap = p[3] * fn if fn > 0.0 else p[5]
    ft = min(max(-p[2] * vt, -cap), cap)
    return fn, ft


@numba.njit(cache=True, inline="always", error_model="numpy")
def linear_spring_dashpot_kernel(p, delta, ddelta, vt, m_eff, d_eff):
    """Sec. 2.2: ``fn = k delta + nu_n ddelta`` [N]; ``ft = -nu_t vt`` [N], ``|ft| <= mu max(fn, 0)``.

    p = (k [kg/s^2], nu_n [kg/s], nu_t [kg/s], mu [-], clamp_attractive [0/1], cap without
    normal force [N]: 0, or inf when mu = inf so that the paper's viscous law is never capped).
    Written without data-dependent branches (min/max), which the compiler turns into selects.
    """
    return _clamped_and_capped(p, p[0] * delta + p[1] * ddelta, vt)


@attrs.frozen
class LinearSpringDashpot(ContactLaw):
    """Linear spring with viscous normal and tangential damping (Sec. 2.2, Table 1).

    ``fn = k delta + nu_n d(delta)/dt``; ``ft = -nu_t v_t``, capped at
    ``mu max(fn, 0)`` as in the authors' published code (``mu = 0.5``; the
    paper states no cap: ``friction = inf`` removes it entirely, also while the
    normal force is attractive). The attractive
    tail of the damping term is kept (paper), or clamped to zero with
    ``clamp_attractive = true``.
    """

    name = "linear-spring-dashpot"
    stiffness_parameter = "stiffness"
    kernel = linear_spring_dashpot_kernel

    stiffness: float = param("4.3 kg/s^2", "[mass]/[time]^2", "normal spring constant k (Table 1)", minimum=0.0,
                             exclusive_minimum=True)
    normal_damping: float = param("2.1e-5 kg/s", "[mass]/[time]", "normal viscous damping nu_n (Table 1)",
                                  minimum=0.0)
    tangential_damping: float = param("4.4e-8 kg/s", "[mass]/[time]", "tangential viscous damping nu_t (Table 1)",
                                      minimum=0.0)
    friction: float = param(0.5, None, "Coulomb cap |ft| <= mu max(fn, 0) (published code); inf: no cap (paper)",
                            minimum=0.0)
    clamp_attractive: bool = param(False, None, "clamp the attractive tail of the normal damping to zero")

    def parameters(self):
        """``(k, nu_n, nu_t, mu, clamp_attractive, cap at fn <= 0)``: the last is derived from ``mu``."""
        base = super().parameters()
        return np.concatenate([base, [math.inf if math.isinf(self.friction) else 0.0]])

    def collision_time(self, m_eff, d_eff=0.0):
        """``t_c = pi / sqrt(k/m_eff - (nu_n/(2 m_eff))^2)`` [s] (docs/physics.md)."""
        w2 = self.stiffness / m_eff - (self.normal_damping / (2.0 * m_eff)) ** 2
        if w2 <= 0.0:
            return math.inf
        return math.pi / math.sqrt(w2)

    def restitution(self, m_eff, d_eff=0.0):
        """Normal restitution ``e_n = exp(-nu_n t_c / (2 m_eff))`` of a binary collision."""
        return math.exp(-self.normal_damping * self.collision_time(m_eff) / (2.0 * m_eff))

    def stability_limit(self, m_eff, d_eff=0.0):
        """Central-difference limit of the damped oscillator, ``(2/w0)(sqrt(1+z^2)-z)`` [s].

        ``w0 = sqrt(k/m_eff)``, ``z = nu_n/(2 m_eff w0)``. The tangential slip of
        a contact relaxes at ``nu_t (1/m_eff + d_i^2/(4 I_i) + d_j^2/(4 I_j))``, which
        for two equal grains (``I = m d^2/10``) is ``3.5 nu_t / m_eff``; its explicit
        limit ``2 / rate`` is respected too (:func:`_explicit_limit`).
        """
        w0 = math.sqrt(self.stiffness / m_eff)
        return _explicit_limit(w0, self.normal_damping / (2.0 * m_eff * w0), self.tangential_damping, m_eff)


def damping_ratio(restitution: float) -> float:
    """The damping ratio ``zeta = -ln e / sqrt(pi^2 + ln^2 e)`` [-] of a linear spring–dashpot whose binary
    collision rebounds with normal restitution ``e`` (the inverse of ``e = exp(-pi zeta / sqrt(1 - zeta^2))``).

    >>> round(damping_ratio(0.86), 5)
    0.04796
    """
    if not 0.0 < restitution <= 1.0:
        raise ValueError(f"a restitution in (0, 1], not {restitution!r}")
    ln_e = math.log(restitution)
    return -ln_e / math.sqrt(math.pi**2 + ln_e**2)


@numba.njit(cache=True, inline="always", error_model="numpy")
def constant_restitution_kernel(p, delta, ddelta, vt, m_eff, d_eff):
    """``fn = k delta + c sqrt(m_eff) ddelta`` [N] with ``c = 2 zeta sqrt(k)`` (so ``nu_n = 2 zeta sqrt(k m_eff)``:
    every pair rebounds with the same ``e_n``); ``ft = -nu_t vt`` [N], ``|ft| <= mu max(fn, 0)`` as in
    :func:`linear_spring_dashpot_kernel`.

    p = (k [kg/s^2], c [kg^0.5/s], nu_t [kg/s], mu [-], clamp_attractive [0/1], cap without normal force [N]).
    """
    return _clamped_and_capped(p, p[0] * delta + p[1] * math.sqrt(m_eff) * ddelta, vt)


@attrs.frozen
class ConstantRestitution(ContactLaw):
    """A linear spring–dashpot with one normal restitution for every pair (not in the paper).

    Table 1's constant ``nu_n`` gives a restitution that depends on the pair's mass: 0.42 for two 80 um
    grains, 0.86 for two 250 um grains, 0.95 for two 500 um grains (``rho_p`` 2700 kg/m^3). Here the normal
    damping of each pair follows from its reduced mass, ``nu_n = 2 zeta sqrt(k m_eff)`` with ``zeta`` from
    ``restitution`` (:func:`damping_ratio`), so every head-on pair rebounds with ``e_n = restitution``; the
    default 0.86 is Table 1's 250 um pair. The spring ``k``, the tangential damping ``nu_t`` and the Coulomb
    cap are Table 1's and the published code's, as in :class:`LinearSpringDashpot`: the tangential
    relaxation rate ``3.5 nu_t / m_eff`` therefore still grows as the grains get smaller.
    """

    name = "constant-restitution"
    stiffness_parameter = "stiffness"
    kernel = constant_restitution_kernel

    stiffness: float = param("4.3 kg/s^2", "[mass]/[time]^2", "normal spring constant k (Table 1)", minimum=0.0,
                             exclusive_minimum=True)
    restitution: float = param(0.86, None, "normal restitution e_n of every head-on pair (Table 1's 250 um pair)",
                               minimum=0.0, exclusive_minimum=True, maximum=1.0)
    tangential_damping: float = param("4.4e-8 kg/s", "[mass]/[time]", "tangential viscous damping nu_t (Table 1)",
                                      minimum=0.0)
    friction: float = param(0.5, None, "Coulomb cap |ft| <= mu max(fn, 0) (published code); inf: no cap (paper)",
                            minimum=0.0)
    clamp_attractive: bool = param(False, None, "clamp the attractive tail of the normal damping to zero")

    @property
    def zeta(self) -> float:
        """The damping ratio of every pair [-]."""
        return damping_ratio(self.restitution)

    def parameters(self):
        """``(k, c = 2 zeta sqrt(k), nu_t, mu, clamp_attractive, cap at fn <= 0)``."""
        c = 2.0 * self.zeta * math.sqrt(self.stiffness)
        return np.array([self.stiffness, c, self.tangential_damping, self.friction, float(self.clamp_attractive),
                         math.inf if math.isinf(self.friction) else 0.0], dtype=np.float64)

    def normal_damping(self, m_eff: float) -> float:
        """``nu_n = 2 zeta sqrt(k m_eff)`` [kg/s] of a pair of reduced mass ``m_eff`` [kg]."""
        return 2.0 * self.zeta * math.sqrt(self.stiffness * m_eff)

    def collision_time(self, m_eff, d_eff=0.0):
        """``t_c = pi / (w0 sqrt(1 - zeta^2))``, ``w0 = sqrt(k/m_eff)`` [s]."""
        return math.pi / (math.sqrt(self.stiffness / m_eff) * math.sqrt(1.0 - self.zeta**2))

    def stability_limit(self, m_eff, d_eff=0.0):
        """The explicit limit [s] of :func:`_explicit_limit` at this law's ``zeta`` (the same for every pair)."""
        return _explicit_limit(math.sqrt(self.stiffness / m_eff), self.zeta, self.tangential_damping, m_eff)
