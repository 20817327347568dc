"""Grains seen by the flow grid: Eq. 10–12 (force and volume shared among slabs).

Slab j of the flow grid is ``[z_j - dz/2, z_j + dz/2]`` around node ``z_j =
j dz``. Each grain stands for a layer of width ``d_i`` (quasi-2D), so its
volume and its horizontal fluid force are spread over the slabs it cuts in
proportion to the volume it has in each (Eq. 12). The bottom and top slabs
take whatever lies below / above the grid, so that every grain's share sums
to exactly one and no momentum leaks.
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, inline="always", error_model="numpy")
def slab_volume(r, s_lo, s_hi):
    """Eq. 12: volume [m^3] of the sphere of radius ``r`` between heights ``s_lo`` and ``s_hi``.

    Heights are measured from the sphere's centre and clipped to ``[-r, r]``;
    ``V = pi (r^2 s - s^3/3)`` evaluated from ``s_lo`` to ``s_hi``.
    """
    if s_lo < -r:
        s_lo = -r
    if s_hi > r:
        s_hi = r
    if s_hi <= s_lo:
        return 0.0
    return math.pi * (r * r * (s_hi - s_lo) - (s_hi * s_hi * s_hi - s_lo * s_lo * s_lo) / 3.0)


@numba.njit(cache=True, inline="always", error_model="numpy")
def slab_range(zi, r, dz, nz):
    """First and last slab (clipped to ``0..nz``) that a sphere of radius ``r`` centred at ``zi`` cuts.

    ``jlo > jhi`` when the sphere lies wholly outside the grid.
    """
    jlo = int(math.floor((zi - r) / dz + 0.5))
    jhi = int(math.floor((zi + r) / dz + 0.5))
    if jlo < 0:
        jlo = 0
    if jhi > nz:
        jhi = nz
    return jlo, jhi


def slab_volumes(z_centre: float, d: float, edges) -> np.ndarray:
    """Eq. 12 for every slab between consecutive ``edges`` [m] (plain Python, for tests and plots)."""
    edges = np.asarray(edges, dtype=float)
    r = 0.5 * d
    s = np.clip(edges - z_centre, -r, r)
    cube = np.pi * (r * r * s - s**3 / 3.0)
    return np.diff(cube)


@numba.njit(cache=True, error_model="numpy")
def deposit(z, d, fdx, vol, n, Lx, dz, nz, Fx, Phi):
    """Eq. 10–11 on the nodes ``0..nz``: ``F`` [N/m^3] and ``Phi`` [-] from the grains.

    ``F_j = sum_i f_x,i (V_ij / V_i) / (Lx d_i dz)``, ``Phi_j = sum_i V_ij / (Lx d_i dz)``.
    Everything below the grid counts in slab 0, above it in slab ``nz``.
    """
    for j in range(nz + 1):
        Fx[j] = 0.0
        Phi[j] = 0.0
    for i in range(n):
        zi = z[i]
        r = 0.5 * d[i]
        jlo, jhi = slab_range(zi, r, dz, nz)
        if jlo > jhi:
            continue
        w = 1.0 / (Lx * d[i] * dz)
        share = fdx[i] / vol[i]
        for j in range(jlo, jhi + 1):
            s_lo = (j - 0.5) * dz - zi if j > 0 else -r
            s_hi = (j + 0.5) * dz - zi if j < nz else r
            v = slab_volume(r, s_lo, s_hi) * w
            Phi[j] += v
            Fx[j] += share * v
