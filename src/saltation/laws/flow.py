"""The 1D boundary-layer flow (Eq. 6–7, Appendix A), and its frozen and absent variants.

Grid: full nodes ``z_j = j dz``, ``j = 0 .. n`` with ``n dz = L_z``, carry the
wind ``u_j`` [m/s]; half nodes ``z_{j+1/2}`` carry the mixing length. Node j
is the centre of the slab ``[z_j - dz/2, z_j + dz/2]`` over which Eq. 10–12
average the grains. Boundary conditions: ``u_0 = 0``; the shear stress
``rho_f u_*^2`` enters through the top face of the top slab.

Kernel signature of a dynamic flow model (numba ``njit``)::

    kernel(p, u, l, Fd, beta, dt, work)

advances ``u`` in place by one flow step ``dt`` [s] given the half-node
mixing length ``l`` [m] and the body force of the grains on the fluid
(Eq. 9) on the full nodes, ``Fd + beta u^{n+1}`` [N/m^3]: ``Fd`` is
explicit, ``beta`` [kg/m^3/s] an optional implicit linear part (zero in the
coupled run, the secant drag coefficient of resting grains in the initial
spin-up); ``p = model.kernel_parameters(...)`` starts with
``(rho_f, nu, u_star, dz)``; ``work`` is a (4, n + 1) scratch array.
"""

from __future__ import annotations

import abc
import math

import attrs
import numba
import numpy as np

from .base import Law
from .mixing import MixingLength


#: ``kind`` -> the compiled step's flag ``FLOW_KIND`` (kernels/loops.py)
FLOW_KINDS = {"none": 0, "frozen": 1, "dynamic": 2}


@attrs.frozen
class FlowModel(Law, abc.ABC):
    """Interface: how the wind evolves. ``kind`` tells the engine what to compile in.

    ``kind`` is ``"dynamic"`` (a kernel advances u every ``update_interval``
    DEM steps and the grains feed back through Eq. 9–12), ``"frozen"`` (u is
    the initial profile and never changes; the grains feel it but do not act
    on it) or ``"none"`` (no flow grid: still air).
    """

    kind = "dynamic"
    kernel = None
    #: the discrete stress of the kernel: "mixing-length" when it is rho_f (nu + l^2 |du/dz|) du/dz on the
    #: half nodes with the given l (App. A), which the steady start's residual and its Newton step for the
    #: eddy stress assume; any other value makes the steady start a plain pseudo-time march that stops when
    #: the wind no longer changes
    stress_form = "mixing-length"
    #: the top boundary: "stress" (rho_f u_*^2 through the top face, the paper's) or "velocity" (u(Lz)
    #: held; the top node is then no unknown and its equation is left out of the residual)
    top_boundary = "stress"

    def kernel_parameters(self, rho_f: float, nu: float, u_star: float, dz: float) -> np.ndarray:
        return np.concatenate(([rho_f, nu, u_star, dz], self.parameters()))

    def step_parameters(self, env) -> np.ndarray:
        return self.kernel_parameters(env.fluid_density, env.viscosity, env.shear_velocity, env.dz)

    def step_kernel(self):
        """The model's kernel when it is dynamic; otherwise the semi-implicit kernel stands in for the name the
        loops call, behind ``FLOW_KIND``, and is never called."""
        return type(self).kernel if self.kind == "dynamic" else semi_implicit_kernel

    def compile_flags(self) -> dict:
        return {"FLOW_KIND": FLOW_KINDS[self.kind]}

    @property
    def evolves(self) -> bool:
        """The wind changes during the run (two-way coupling, Eq. 9-12): ``kind`` dynamic."""
        return self.kind == "dynamic"

    @property
    def has_grid(self) -> bool:
        """There is a wind to start (Sec. 2.3): ``kind`` dynamic or frozen."""
        return self.kind != "none"


@numba.njit(cache=True, error_model="numpy")
def semi_implicit_kernel(p, u, l, Fd, beta, dt, work):
    """App. A: ``rho_f (u_j^{n+1} - u_j^n)/dt = (tau*_{j+1/2} - tau*_{j-1/2})/dz - Fd_j^n - beta_j u_j^{n+1}``.

    ``tau*_{j+1/2} = rho_f (nu + l_{j+1/2}^2 |u_{j+1}^n - u_j^n|/dz) (u_{j+1}^{n+1} - u_j^{n+1})/dz``
    (Eq. 7 with the eddy viscosity lagged), ``tau_top = rho_f u_*^2``, ``u_0 = 0``:
    a tridiagonal system, solved by the Thomas algorithm. p = (rho_f, nu, u_star, dz).
    """
    rho = p[0]
    nu = p[1]
    ustar = p[2]
    dz = p[3]
    n = u.shape[0] - 1
    b = work[1]  # eliminated diagonal
    c = work[2]  # upper diagonal
    r = work[3]  # eliminated right-hand side
    lam = dt / (dz * dz)
    inv_dz = 1.0 / dz
    km = nu + l[0] * l[0] * abs(u[1] - u[0]) * inv_dz  # eddy viscosity at z_{1/2}
    for j in range(1, n + 1):
        # one fused sweep: coefficients of row j (Eq. 7 with K lagged) and forward elimination
        if j < n:
            kp = nu + l[j] * l[j] * abs(u[j + 1] - u[j]) * inv_dz
        else:
            kp = 0.0
        a = -lam * km
        cj = -lam * kp
        bj = 1.0 + lam * (km + kp) + dt * beta[j] / rho
        rj = u[j] - dt * Fd[j] / rho
        if j == n:
            rj += dt * ustar * ustar * inv_dz
        if j > 1:
            w = a / b[j - 1]
            bj -= w * c[j - 1]
            rj -= w * r[j - 1]
        b[j] = bj
        c[j] = cj
        r[j] = rj
        km = kp
    u[n] = r[n] / b[n]
    for j in range(n - 1, 0, -1):
        u[j] = (r[j] - c[j] * u[j + 1]) / b[j]
    u[0] = 0.0


@attrs.frozen
class MixingLengthFlow(FlowModel):
    """Eq. 6–7 with the mixing length of Eq. 8 and the semi-implicit scheme of App. A.

    The shear stress at the top is held at ``rho_f u_*^2`` (the paper's choice).
    """

    name = "mixing-length"
    kind = "dynamic"
    kernel = semi_implicit_kernel


@attrs.frozen
class FrozenFlow(FlowModel):
    """The particle-free steady profile over a wall at the bed surface, never updated.

    The grains feel this wind (drag) but do not act on it: one-way coupling.
    """

    name = "frozen"
    kind = "frozen"


@attrs.frozen
class NoFlow(FlowModel):
    """No flow grid at all: the grains move in still air (u = 0 everywhere)."""

    name = "none"
    kind = "none"


def shear_stress(u, l, dz, rho_f, nu):
    """Eq. 7 on the half nodes: ``tau = rho_f (nu + l^2 |du/dz|) du/dz`` [Pa]."""
    dudz = np.diff(u) / dz
    return rho_f * (nu + np.asarray(l) ** 2 * np.abs(dudz)) * dudz


def steady_profile(n: int, dz: float, z_wall: float, u_star: float, nu: float, mixing: MixingLength,
                   max_iter: int = 200, rtol: float = 1e-13):
    """Particle-free steady wind over a wall at ``z_wall`` (Sec. 2.3), exact for the discrete scheme.

    Below and at ``z_wall`` the wind is zero. Above it, constant shear stress
    ``rho_f u_*^2`` in Eq. 7 gives, on every half node,
    ``du/dz = (-nu + sqrt(nu^2 + 4 l^2 u_*^2)) / (2 l^2)``; the mixing length
    (steady ``kappa``) and the wind are iterated to a fixed point.
    Returns ``(u, l)`` on the full and half nodes.
    """
    u = np.zeros(n + 1)
    l = np.zeros(n)
    p = mixing.parameters()
    kernel = type(mixing).kernel
    jb = int(math.floor(z_wall / dz + 1e-9)) if z_wall > 0 else 0
    for _ in range(max_iter):
        kernel(p, u, l, dz, nu, u_star, True)
        l2 = l[jb:] ** 2
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(l2 > 0.0, (-nu + np.sqrt(nu * nu + 4.0 * l2 * u_star**2)) / (2.0 * np.where(l2 > 0, l2, 1.0)),
                         u_star**2 / nu)
        new = np.zeros(n + 1)
        new[jb + 1:] = np.cumsum(s) * dz
        change = np.max(np.abs(new - u))
        u = new
        if change <= rtol * max(np.max(np.abs(u)), 1e-300):
            break
    kernel(p, u, l, dz, nu, u_star, True)
    return u, l
