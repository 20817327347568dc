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


@numba.njit(cache=True, inline="always", error_model="numpy")
def linear_spring_dashpot_kernel(p, delta, ddelta, vt, m_eff, d_eff):
    """Sec. 2.2: ``fn = k delta + nu_n ddelta`` [N]; ``ft = -nu_t vt`` [N], ``|ft| <= mu max(fn, 0)``.

    p = (k [kg/s^2], nu_n [kg/s], nu_t [kg/s], mu [-], clamp_attractive [0/1], cap without
    normal force [N]: 0, or inf when mu = inf so that the paper's viscous law is never capped).
    Written without data-dependent branches (min/max), which the compiler turns into selects.
    """
    fn = p[0] * delta + p[1] * ddelta
    if p[4] != 0.0:
        fn = max(fn, 0.0)
    cap = p[3] * fn if fn > 0.0 else p[5]
    ft = min(max(-p[2] * vt, -cap), cap)
    return fn, ft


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
        limit ``2 / rate`` is respected too.
        """
        w0 = math.sqrt(self.stiffness / m_eff)
        zeta = self.normal_damping / (2.0 * m_eff * w0)
        limit = (2.0 / w0) * (math.sqrt(1.0 + zeta * zeta) - zeta)
        if self.tangential_damping > 0.0:
            rate = 3.5 * self.tangential_damping / m_eff
            limit = min(limit, 2.0 / rate)
        return limit
