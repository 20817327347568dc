"""Fluid force on a grain (Eq. 3–5).

Kernel signature (numba ``njit``, SI floats)::

    fx, fz = kernel(p, wx, wz, d)

with ``(wx, wz) = u - v`` the slip of the wind over the grain [m/s], ``d``
the grain diameter [m] and ``p = law.kernel_parameters(fluid)``, whose first
two entries are the fluid density ``rho_f`` [kg/m^3] and kinematic viscosity
``nu`` [m^2/s], followed by the law's own parameters. The result is the drag
force [N] on the grain. Buoyancy (Eq. 4, with ``d^3``: the ``d^2`` of the
extracted text is dimensionally wrong) is applied by the engine as the
reduced gravity ``g (1 - rho_f/rho_p)``, identical to the force
``pi/6 d^3 rho_f g`` upward.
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
class DragLaw(Law, abc.ABC):
    """Interface: drag force on a sphere from the slip velocity.

    ``active`` (a capability, class attribute): False for a law that exerts no drag at all, whose loop the
    compiled step then leaves out (flag ``HAS_DRAG``).
    """

    kernel = None
    active: ClassVar[bool] = True

    def kernel_parameters(self, rho_f: float, nu: float) -> np.ndarray:
        return np.concatenate(([rho_f, nu], self.parameters()))

    def step_parameters(self, env) -> np.ndarray:
        return self.kernel_parameters(env.fluid_density, env.viscosity)

    def compile_flags(self) -> dict:
        return {"HAS_DRAG": bool(type(self).active)}

    def evaluate(self, rho_f, nu, wx, wz, d):
        """Plain-Python evaluation (the kernel's source run by the interpreter)."""
        return type(self).kernel.py_func(self.kernel_parameters(rho_f, nu), wx, wz, d)

    def terminal_velocity(self, d, rho_p, rho_f, nu, g):
        """Settling speed [m/s] in still air: the root of ``drag(v) = m g (1 - rho_f/rho_p)`` (scipy brentq).

        Works for any drag law through its kernel; subclasses may override it with a closed form.
        """
        from scipy.optimize import brentq

        weight = (rho_p - rho_f) * math.pi / 6.0 * d**3 * g
        p = self.kernel_parameters(rho_f, nu)
        kernel = type(self).kernel

        def excess(v):
            return kernel(p, 0.0, v, d)[1] - weight

        hi = 1.0
        while excess(hi) < 0.0:
            hi *= 2.0
            if hi > 1e6:
                return math.inf
        return brentq(excess, 0.0, hi, xtol=1e-14, rtol=1e-13)


@numba.njit(cache=True, inline="always", error_model="numpy")
def duran2012_kernel(p, wx, wz, d):
    """Eq. 3 with Eq. 5: ``f = pi/8 rho_f d^2 Cd |w| w`` [N], ``Cd = (sqrt(Cd_inf) + sqrt(Ru_c/Ru))^2``.

    ``Ru = |w| d / nu``. Written as ``Cd |w| = (sqrt(Cd_inf |w|) + sqrt(Ru_c nu / d))^2``,
    which is finite at zero slip. p = (rho_f, nu, Cd_inf, Ru_c).
    """
    w = math.sqrt(wx * wx + wz * wz)
    c = math.sqrt(p[2] * w) + math.sqrt(p[3] * p[1] / d)
    coef = 0.125 * math.pi * p[0] * d * d * c * c
    return coef * wx, coef * wz


@attrs.frozen
class Duran2012Drag(DragLaw):
    """Eq. 3 and 5 (Durán et al. 2012): ``Cd = (sqrt(Cd_inf) + sqrt(Ru_c/Ru))^2``."""

    name = "duran2012"
    kernel = duran2012_kernel

    cd_inf: float = param(0.5, None, "drag coefficient in the turbulent limit Cd_inf (Table 1)", minimum=0.0)
    ru_c: float = param(24.0, None, "critical particle Reynolds number Ru_c (Table 1)", minimum=0.0)

    def terminal_velocity(self, d, rho_p, rho_f, nu, g):
        """Settling speed [m/s] in still air: ``m g (1 - rho_f/rho_p) = pi/8 rho_f d^2 Cd v^2``.

        Closed form of Eq. 5 in ``sqrt(v)``: ``sqrt(Cd_inf) v + sqrt(Ru_c nu/d) sqrt(v) = sqrt(W)``
        with ``W = (4/3) (rho_p/rho_f - 1) g d``.
        """
        W = 4.0 / 3.0 * (rho_p / rho_f - 1.0) * g * d
        a, b, c = math.sqrt(self.cd_inf), math.sqrt(self.ru_c * nu / d), -math.sqrt(W)
        if a == 0.0:
            return (c / b) ** 2
        s = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
        return s * s


@numba.njit(cache=True, inline="always", error_model="numpy")
def no_drag_kernel(p, wx, wz, d):
    """No fluid drag at all (vacuum); the engine then skips the drag loop entirely."""
    return 0.0, 0.0


@attrs.frozen
class NoDrag(DragLaw):
    """No drag: a scene without fluid forces (the drag loop is not compiled in)."""

    name = "none"
    kernel = no_drag_kernel
    active = False
