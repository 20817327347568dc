"""The 1D boundary layer with a Dirichlet condition at the top: ``u(Lz) = U_top`` (README.md: Eq. F1-F3).

Grid and symbols as in :mod:`saltation.laws.flow`: full nodes ``z_j = j dz``,
``j = 0 .. n`` (``n dz = Lz``) carry the wind ``u_j`` [m/s], half nodes
carry the mixing length ``l_{j+1/2}`` [m]; ``rho_f`` [kg/m^3], ``nu``
[m^2/s]; ``Fd_j + beta_j u_j^{n+1}`` [N/m^3] is the body force of the
grains on the fluid (Eq. 9).

(F1) the paper's Eq. 6-7 in the semi-implicit scheme of its App. A, on the
    interior nodes ``j = 1 .. n-1``::

        rho_f (u_j^{n+1} - u_j^n)/dt = (tau*_{j+1/2} - tau*_{j-1/2})/dz - Fd_j - beta_j u_j^{n+1}
        tau*_{j+1/2} = rho_f (nu + l_{j+1/2}^2 |u_{j+1}^n - u_j^n|/dz) (u_{j+1}^{n+1} - u_j^{n+1})/dz

(F2) boundaries: ``u_0 = 0`` and, instead of the paper's stress
    ``tau(Lz) = rho_f u_*^2``, the speed ``u_n = U_top`` [m/s]. The known
    ``u_n`` moves to the right-hand side of row ``n - 1``; rows ``1 .. n-1``
    are a tridiagonal system solved by the Thomas algorithm. The top node
    is not advanced, so the grains' force on it has no effect there; the
    stress at the top, ``tau*_{n-1/2}``, is whatever the layer needs.

(F3) ``U_top``: the parameter ``top_speed``, or with ``top_speed = 0`` the
    top speed the wind has when the flow starts, which the engine sets to
    the particle-free steady profile for the scene's ``u_*`` over a wall at
    the bed surface (Sec. 2.3; ``saltation.laws.flow.steady_profile``).
    That profile has constant stress ``rho_f u_*^2`` and is therefore also
    the steady state of (F1)-(F2) without grains: the default scene starts
    from the same wind as with the paper's flow model.
"""

from __future__ import annotations

import attrs
import numba
from saltation import FlowModel
from saltation.laws.base import param


@numba.njit(cache=True, error_model="numpy")
def fixed_top_kernel(p, u, l, Fd, beta, dt, work):
    """(F1)-(F3): advance ``u`` by one flow step ``dt`` [s] with ``u_0 = 0`` and ``u_n = U_top``.

    p = (rho_f [kg/m^3], nu [m^2/s], u_star [m/s] (unused here), dz [m], top_speed [m/s]; 0: hold u_n).
    """
    rho = p[0]
    nu = p[1]
    dz = p[3]
    n = u.shape[0] - 1
    top = p[4] if p[4] > 0.0 else u[n]
    b = work[1]  # eliminated diagonal
    c = work[2]  # upper diagonal
    r = work[3]  # eliminated right-hand side
    lam = dt / (dz * dz)
    inv_dz = 1.0 / dz
    km = nu + l[0] * l[0] * abs(u[1] - u[0]) * inv_dz  # eddy viscosity at z_{1/2}
    for j in range(1, n):
        kp = nu + l[j] * l[j] * abs(u[j + 1] - u[j]) * inv_dz
        a = -lam * km
        cj = -lam * kp
        bj = 1.0 + lam * (km + kp) + dt * beta[j] / rho
        rj = u[j] - dt * Fd[j] / rho
        if j == n - 1:  # u_n is known: its term goes to the right-hand side
            rj -= cj * top
            cj = 0.0
        if j > 1:
            w = a / b[j - 1]
            bj -= w * c[j - 1]
            rj -= w * r[j - 1]
        b[j] = bj
        c[j] = cj
        r[j] = rj
        km = kp
    u[n] = top
    for j in range(n - 1, 0, -1):
        u[j] = (r[j] - c[j] * u[j + 1]) / b[j]
    u[0] = 0.0


@attrs.frozen
class FixedTopFlow(FlowModel):
    """Eq. 6-8 with the wind speed held at the top of the domain instead of the shear stress (README: F1-F3).

    The alternative boundary condition the paper's Discussion names: a wind
    tunnel's free stream rather than the paper's constant-stress layer.
    """

    name = "fixed-top"
    kind = "dynamic"
    kernel = fixed_top_kernel
    stress_form = "mixing-length"  # (F1): the paper's stress with the given mixing length
    top_boundary = "velocity"  # (F2): u_n held, its equation not in the steady residual

    top_speed: float = param("0 m/s", "[length]/[time]", "wind speed U_top held at z = Lz; 0: the top speed of the "
                             "initial wind (the particle-free steady profile for the scene's u_*)", minimum=0.0)
