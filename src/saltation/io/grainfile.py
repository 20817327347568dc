"""Grain files: a CSV ``x,z,d,vx,vz,omega,fixed`` (SI units, ``fixed`` 0 or 1) or a bed netCDF, checked.

The engine takes :class:`~saltation.kernels.state.Grains`; this module reads them from a file and
refuses what cannot be simulated, naming the scene key (``grains.file``) and the offending grain.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from ..core.errors import SceneError
from ..kernels.state import COLUMNS, Grains
from .bedfile import read_bed


def read_grain_file(path: Path, key: str = "grains.file") -> Grains:
    """Read a CSV (``x,z,d,vx,vz,omega,fixed``) or a bed netCDF; refuse what cannot be simulated."""
    path = Path(path)
    if not path.exists():
        raise SceneError(key, str(path), "expected an existing grain file (CSV or bed netCDF)")
    if path.suffix in (".nc", ".nc4", ".h5"):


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
