"""Turbulent mixing length (Eq. 8 with the wall value Eq. 13).

The mixing length lives on the half nodes ``z_{j+1/2} = (j + 1/2) dz`` of
the staggered flow grid (Appendix A). Kernel signature (numba ``njit``)::

    kernel(p, u, l, dz, nu, u_star, steady)

fills ``l[0 .. n-1]`` [m] in place from the wind ``u[0 .. n]`` [m/s] on the
full nodes; ``dz`` [m], ``nu`` [m^2/s], ``u_star`` [m/s]; ``steady`` selects
the von Kármán constant of the steady initial profile (``kappa``) or of the
transient run (``kappa_transient``).
"""

from __future__ import annotations

import abc
import math

import attrs
import numba
import numpy as np

from .base import Law, param


@attrs.frozen
class MixingLength(Law, abc.ABC):
    """Interface: the mixing-length profile l(z) from the wind profile u(z)."""

    kernel = None

    def evaluate(self, u, dz, nu, u_star, steady=False):
        """Plain-Python evaluation; returns a new array of the half-node values."""
        l = np.zeros(len(u) - 1)
        type(self).kernel.py_func(self.parameters(), np.asarray(u, float), l, dz, nu, u_star, steady)
        return l


@numba.njit(cache=True, error_model="numpy")
def duran2012_mixing_kernel(p, u, l, dz, nu, u_star, steady):
    """Eq. 13 at ``z = dz/2`` then Eq. 8 marched upward, implicit per cell (App. A).

    Wall: ``l = kappa z [1 - exp(-z u_star / (R_vD nu))]``.
    March: ``(l_{j+1/2} - l_{j-1/2})/dz = kappa [1 - exp(-sqrt(u_j (l_{j-1/2} + l_{j+1/2}) / (2 nu Rc)))]``,
    solved by Newton from the upper bound ``l_{j-1/2} + kappa dz``; the residual is
    convex and increasing past its root, so the iteration converges monotonically.
    With ``absolute_wind`` (p[4] = 1, the default) ``u_j`` in the bracket is ``|u_j|``, as in the authors'
    published code (``itter_l``); with p[4] = 0, ``l`` is held constant across a node where ``u_j <= 0``.
    p = (kappa, kappa_transient, Rc, R_vD, absolute_wind).
    """
    kappa_wall = p[0]
    kappa = p[0] if steady else p[1]
    rc = p[2]
    rvd = p[3]
    absolute = p[4] != 0.0
    z = 0.5 * dz
    l[0] = kappa_wall * z * (1.0 - math.exp(-z * u_star / (rvd * nu)))
    kdz = kappa * dz
    for j in range(1, l.shape[0]):
        lp = l[j - 1]
        uj = u[j]
        if absolute:
            uj = abs(uj)
        elif uj <= 0.0:
            l[j] = lp
            continue
        c = uj / (2.0 * nu * rc)
        if c * lp < 1e-24:
            # nearly still air (deep in the bed): the bracket is ~sqrt(2 c l) << 1, no iteration needed
            l[j] = lp + kdz * (1.0 - math.exp(-math.sqrt(2.0 * c * lp)))
            continue
        L = lp + kdz
        if c * (lp + L) > 1600.0:
            # sqrt(...) > 40: exp(-40) ~ 4e-18, the bracket is 1 to round-off (most of the boundary layer)
            l[j] = L
            continue
        for _ in range(50):
            s = math.sqrt(c * (lp + L))
            e = math.exp(-s)
            g = L - lp - kdz * (1.0 - e)
            if g <= 1e-15 * L:
                break
            dg = 1.0 - kdz * e * c / (2.0 * s)
            step = g / dg
            L -= step
            if step <= 1e-13 * L:
                break
        l[j] = L


@attrs.frozen
class Duran2012MixingLength(MixingLength):
    """Eq. 8 (Durán et al. 2012) from the van Driest-like wall value Eq. 13.

    ``kappa`` (Table 1: 0.41) is used in the wall value and in the
    particle-free profile that starts the initial flow; ``kappa_transient``
    (0.40 in the authors' published code, and the value the paper's text
    gives with Eq. 8) in every march of the time-dependent flow, including
    the spin-up with the grains held fixed (Sec. 2.3).
    """

    name = "duran2012"
    kernel = duran2012_mixing_kernel

    kappa: float = param(0.41, None, "von Karman constant of the wall value and the particle-free profile (Table 1)",
                         minimum=0.0, exclusive_minimum=True)
    kappa_transient: float = param(0.40, None, "von Karman constant of the transient march (published code)",
                                   minimum=0.0, exclusive_minimum=True)
    rc: float = param(7.0, None, "Rc of Eq. 8", minimum=0.0, exclusive_minimum=True)
    r_vd: float = param(26.0, None, "R_vD of the wall value Eq. 13", minimum=0.0, exclusive_minimum=True)
    absolute_wind: bool = param(True, doc="Eq. 8 with |u_j| where the wind reverses (the authors' published code, "
                                           "itter_l); false holds l constant across a node where u_j <= 0")
