"""A user's drag law, written outside the package as a user would: a subclass of DragLaw with its own
numba kernel (the same formula as the built-in Eq. 3-5 law, typed out again).

    saltation bench --steps 3000 --repeats 5 --compare-user-law

runs the default scene (static bed, one thread) with it and with the built-in law, three interleaved
rounds, and prints the ratio of the medians: a user's kernel is compiled into the step exactly like a
built-in one (docs/performance.md). Not run on its own; ``saltation bench`` imports it by name
(``drag.law = "user_law:UserDrag"``), as a scene can name any law by import path."""

import math

import attrs
import numba

from saltation.laws.base import param
from saltation.laws.drag import DragLaw


@numba.njit(cache=True, inline="always", error_model="numpy")
def user_drag_kernel(p, wx, wz, d):
    """Eq. 3 and 5, as a user would type it: f = pi/8 rho_f d^2 Cd |w| w. p = (rho_f, nu, Cd_inf, Ru_c)."""
    w = math.sqrt(wx * wx + wz * wz)
    a = math.sqrt(p[2] * w) + math.sqrt(p[3] * p[1] / d)
    c = 0.125 * math.pi * p[0] * d * d * a * a
    return c * wx, c * wz


@attrs.frozen
class UserDrag(DragLaw):
    """The Durán et al. (2012) drag, as a user's plugin."""

    name = "user-duran"
    kernel = user_drag_kernel
    cd_inf: float = param(0.5, None, "drag coefficient in the turbulent limit", minimum=0.0)
    ru_c: float = param(24.0, None, "critical particle Reynolds number", minimum=0.0)
