"""A column of independent particles driven by the turbulence model, for the analytic tests of tests/test_turbulence.py.

Each particle gets its fluctuation from the engine's own per-grain update
(:func:`saltation.kernels.turbulence_loops.fluctuation`: the law's kernel, the
drag response time, the counter-based random numbers), every ``h`` seconds,
in a frozen wind ``u`` (nodes) with mixing length ``l`` (half nodes), between
reflecting walls at ``zlo`` and ``zhi`` (height, vertical velocity and the
vertical fluctuation reversed). Between updates a *tracer* moves with the
wind it sees, ``v = (u(z) + u', w' - w_fall)``; a *grain* relaxes to it under
the drag law and reduced gravity ``g_eff``, exactly for the held fluctuation:
``v -> v* + (v - v*) exp(-h/tau)`` with the secant response time
``tau = m |s| / |f(|s|)|`` and ``v* = (u(z) + u', w' - g_eff tau)``, whose
fixed point is the drag law's terminal velocity. Only what the engine does
with these numbers (contacts, the flow's response) is left out, which these
tests do not need.
"""

import math

import numba
import numpy as np

from saltation.kernels.loops import _wind_at, drag_kernel
from saltation.kernels.rng import stream_key
from saltation.kernels.turbulence_loops import fluctuation


@numba.njit(cache=True, error_model="numpy")
def advance(P, tp, dp, u, l, dz, nz, ztop, floor, ceiling, zlo, zhi, h, g_eff, w_fall, d, m, tracer, step0, nupd):
    """``nupd`` updates from update number ``step0``; ``P`` (9 x n) holds z, vx, vz, u', w', ug, wg, un, wn;
    ``floor`` and ``ceiling`` [m/s] as the engine passes them (the law's cutoff and ceiling times u_*)."""
    n = P.shape[1]
    for k in range(nupd):
        key = stream_key(tp[0], tp[1], step0 + k)
        for i in range(n):
            z = P[0, i]
            un, wn, uf, wf, ug, wg = fluctuation(tp, dp, key, h, u, l, dz, nz, ztop, floor, ceiling, z, P[1, i],
                                                 P[2, i], d, m, float(i), P[3, i], P[4, i], P[5, i], P[6, i],
                                                 P[7, i], P[8, i])
            P[3, i] = uf
            P[4, i] = wf
            P[5, i] = ug
            P[6, i] = wg
            P[7, i] = un
            P[8, i] = wn
            U = _wind_at(u, z, dz, nz, ztop) + uf
            if tracer:
                P[1, i] = U
                P[2, i] = wf - w_fall
                z += P[2, i] * h
            else:
                sx = U - P[1, i]
                sz = wf - P[2, i]
                s = max(math.sqrt(sx * sx + sz * sz), 1e-9)
                fd, _ = drag_kernel(dp, s, 0.0, d)
                tau = m * s / fd
                r = math.exp(-h / tau)
                tz = wf - g_eff * tau
                z += tz * h + (P[2, i] - tz) * tau * (1.0 - r)
                P[1, i] = U + (P[1, i] - U) * r
                P[2, i] = tz + (P[2, i] - tz) * r
            if z < zlo or z > zhi:
                z = 2.0 * (zlo if z < zlo else zhi) - z
                P[2, i] = -P[2, i]
                P[4, i] = -P[4, i]
                P[6, i] = -P[6, i]
                P[8, i] = -P[8, i]
            P[0, i] = z


def log_law(u_star, ztop, dz=2e-4, z0=1e-5, kappa=0.41):
    """A frozen log-law wind on the engine's staggered grid: ``u_j = u_*/kappa ln(z_j/z0)``, ``l = kappa z``."""
    nz = int(round(ztop / dz))
    zn = np.arange(nz + 1) * dz
    u = np.zeros(nz + 1)
    u[1:] = u_star / kappa * np.log(zn[1:] / z0)
    return u, kappa * (zn[:-1] + 0.5 * dz), dz, nz


def particles(z, n):
    """The state array of :func:`advance` for particles at heights ``z`` (at rest, no fluctuation yet)."""
    P = np.zeros((9, n))
    P[0] = z
    return P
