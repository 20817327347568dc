"""Quantities of a run's state now, computed in Python from the engine's arrays (SI).

Example
-------
>>> import numpy as np
>>> from saltation.kernels.state import Grains
>>> from saltation.engine.diagnostics import flux_of, kinetic_energy_of
>>> G = Grains(np.zeros(2), np.zeros(2), np.full(2, 1e-4), np.array([1.0, 0.0]), np.zeros(2), np.zeros(2),
...            np.array([False, True])).pack(2650.0)
>>> round(kinetic_energy_of(G, 1) * 1e9, 4)  # 0.5 m v^2 of the one mobile grain [nJ]
0.6938
>>> round(flux_of(G, 1, 0.01) * 1e6, 4)       # V v / (d Lx) [mm^2/s]
0.5236
"""

from __future__ import annotations

import numpy as np

from ..kernels import layout
from ..kernels.layout import D, FDX, OM, VOL, VX, VZ, Z
from ..kernels.slabs import deposit


def volume_fraction_of(G, n: int, length: float, dz: float, nz: int) -> np.ndarray:
    """Eq. 11 on the flow grid (``nz + 1`` nodes of spacing ``dz`` [m]) for the grains of ``G`` [-]."""
    Fx = np.zeros(nz + 1)
    Phi = np.zeros(nz + 1)
    deposit(G[Z], G[D], G[FDX], G[VOL], n, length, dz, nz, Fx, Phi)
    return Phi


def flux_of(G, nm: int, length: float) -> float:
    """``sum_i V_i u_x,i / (d_i Lx)`` over the ``nm`` mobile grains [m^2/s] (the summand of Eq. 14)."""
    return float(np.sum(G[VOL, :nm] * G[VX, :nm] / G[D, :nm]) / length)


def kinetic_energy_of(G, nm: int) -> float:
    """Translational and rotational kinetic energy of the mobile grains [J] (3D spheres, I = m d^2 / 10)."""
    m = G[layout.M, :nm]
    inertia = m * G[D, :nm] ** 2 / 10.0
    return float(0.5 * np.sum(m * (G[VX, :nm] ** 2 + G[VZ, :nm] ** 2)) + 0.5 * np.sum(inertia * G[OM, :nm] ** 2))
