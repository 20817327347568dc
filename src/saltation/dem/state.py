"""Grain state: positions, velocities, sizes, fixed flags; and grain files.

:class:`Grains` is the plain, user-facing form (SI numpy arrays, one entry
per grain, mobile grains first). The engine packs it into one float64
array ``G[row, grain]`` (rows in :mod:`saltation.coupling.loops`) with the
masses ``m = rho_p pi d^3 / 6`` and inertias ``I = m d^2 / 10`` of 3D
spheres (Sec. 2.1).

Grain files: a CSV with the header ``x,z,d,vx,vz,omega,fixed`` (SI units,
``fixed`` 0 or 1), or a bed netCDF written by ``saltation bed``.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import attrs
import numpy as np

from ..errors import SceneError
from ..coupling import loops

COLUMNS = ("x", "z", "d", "vx", "vz", "omega", "fixed")


@attrs.define
class Grains:
    """Grain arrays in SI units; ``fixed`` grains never move."""

    x: np.ndarray
    z: np.ndarray
    d: np.ndarray
    vx: np.ndarray
    vz: np.ndarray
    omega: np.ndarray
    fixed: np.ndarray

    @property
    def count(self) -> int:
        return int(self.d.size)

    @property
    def mobile_count(self) -> int:
        return int(np.count_nonzero(~self.fixed))

    def ordered(self) -> "Grains":
        """Mobile grains first (stable order), as the engine requires."""
        order = np.argsort(self.fixed, kind="stable")
        return Grains(*(getattr(self, c)[order] for c in COLUMNS))

    def copy(self) -> "Grains":
        return Grains(*(np.array(getattr(self, c)) for c in COLUMNS))

    @classmethod
    def from_G(cls, G, nm):
        n = G.shape[1]
        fixed = np.arange(n) >= nm
        return cls(G[loops.X].copy(), G[loops.Z].copy(), G[loops.D].copy(), G[loops.VX].copy(),
                   G[loops.VZ].copy(), G[loops.OM].copy(), fixed)

    def pack(self, rho_p: float) -> np.ndarray:
        """The engine's ``G`` array (mobile grains must come first)."""
        g = self.ordered()
        n = g.count
        G = np.zeros((loops.NROWS, n))
        G[loops.X] = g.x
        G[loops.Z] = g.z
        G[loops.VX] = np.where(g.fixed, 0.0, g.vx)
        G[loops.VZ] = np.where(g.fixed, 0.0, g.vz)
        G[loops.OM] = np.where(g.fixed, 0.0, g.omega)
        G[loops.D] = g.d
        vol = math.pi / 6.0 * g.d**3
        m = rho_p * vol
        G[loops.VOL] = vol
        G[loops.M] = m
        G[loops.INV_M] = np.where(g.fixed, 0.0, 1.0 / m)
        G[loops.INV_I] = np.where(g.fixed, 0.0, 10.0 / (m * g.d**2))
        G[loops.XREF] = g.x
        G[loops.ZREF] = g.z + 1e6  # a displacement that forces a list build before the first force evaluation
        return G


def read_grain_file(path: Path, key: str = "grains.file") -> Grains:
    """Read a CSV (``x,z,d,vx,vz,omega,fixed``) or a bed netCDF; refuse what cannot be simulated."""
    path = Path(path)
    if not path.exists():
        raise SceneError(key, str(path), "expected an existing grain file (CSV or bed netCDF)")
    if path.suffix in (".nc", ".nc4", ".h5"):
        from ..io.bedfile import read_bed

        return read_bed(path, key)
    try:
        with open(path) as fh:
            header = [h.strip() for h in fh.readline().strip().split(",")]
        missing = [c for c in COLUMNS if c not in header]
        if missing:
            raise SceneError(key, str(path), f"expected CSV columns {','.join(COLUMNS)}; missing {','.join(missing)}")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # numpy warns on an empty file; refused below
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except SceneError:
        raise
    except Exception as exc:
        raise SceneError(key, str(path), f"cannot be read as CSV ({type(exc).__name__}: {exc})") from None
    if data.size == 0:
        raise SceneError(key, str(path), "expected at least one grain row below the header")
    if data.shape[1] != len(header):
        raise SceneError(key, str(path), f"expected {len(header)} values per row")
    cols = {h: data[:, i] for i, h in enumerate(header)}
    g = Grains(*(np.asarray(cols[c], dtype=float) for c in COLUMNS[:-1]), cols["fixed"] != 0)
    return g


def check_grains(g: Grains, Lx: float, key: str = "grains.file") -> Grains:
    """Refuse non-finite values, non-positive diameters and grains outside the periodic domain."""
    for c in COLUMNS[:-1]:
        a = getattr(g, c)
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise SceneError(key, f"grain {bad[0]}", f"expected finite values; column {c} is {a[bad[0]]}")
    bad = np.flatnonzero(g.d <= 0)
    if bad.size:
        raise SceneError(key, f"grain {bad[0]}", f"expected a positive diameter, got d = {g.d[bad[0]]} m")
    bad = np.flatnonzero((g.x < 0) | (g.x >= Lx))
    if bad.size:
        raise SceneError(key, f"grain {bad[0]}", f"expected 0 <= x < domain.length = {Lx} m, got x = {g.x[bad[0]]}")
    return g
