"""Transport observables from the in-loop accumulators (Eq. 14–15).

``Qg[w, i]`` holds ``sum_n (V_i/d_i) u_x,i^n dt / Lx`` over the samples of
window ``w``; ``Qz[w, i, j]`` the same quantity resolved on the slabs of the
flow grid (per unit height). Dividing by the window length ``T`` gives
Eq. 14 and the vertical flux profile q(z).
"""

from __future__ import annotations

import numpy as np


def d50_transport(d, q) -> float:
    """Eq. 15: sort grains by diameter; the first diameter at which the cumulative flux reaches half the total.

    Returns NaN when the total flux is not positive (no transport).
    """
    d = np.asarray(d, dtype=float)
    q = np.asarray(q, dtype=float)
    total = q.sum()
    if not total > 0:
        return float("nan")
    order = np.argsort(d, kind="stable")
    c = np.cumsum(q[order])
    k = int(np.searchsorted(c, 0.5 * total))
    return float(d[order][min(k, d.size - 1)])


def flux_outputs(Qg, Qz, d, wtime):
    """The output variables of Eq. 14–15 for every window (see docs/output.md).

    ``wtime[w]`` is the sampled length T of window w (the sum of the sample
    weights, so a window that does not fall on whole samples is still
    normalised exactly); an empty window gives NaN.
    """
    T = np.asarray(wtime, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(T > 0, 1.0 / np.where(T > 0, T, 1.0), np.nan)
    grain_flux = Qg * inv[:, None]
    profile_g = Qz * inv[:, None, None]  # (w, grain, z)
    flux_profile = profile_g.sum(axis=1)
    total = grain_flux.sum(axis=1)
    d50 = np.array([d50_transport(d, grain_flux[w]) for w in range(len(T))])
    nz = Qz.shape[2]
    d50z = np.full((len(T), nz), np.nan)
    for w in range(len(T)):
        for j in range(nz):
            col = profile_g[w, :, j]
            if np.any(col != 0):
                d50z[w, j] = d50_transport(d, col)
    return {"grain_flux": grain_flux, "total_flux": total, "flux_profile": flux_profile,
            "d50_transport": d50, "d50_transport_profile": d50z, "window_length": T}
