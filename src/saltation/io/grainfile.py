"""Grain files: a CSV ``x,z,d,vx,vz,omega,fixed`` (SI units, ``fixed`` 0 or 1) or a bed netCDF, checked.

The engine takes :class:`~saltation.kernels.state.Grains`; this module reads them from a file and
refuses what cannot be simulated, naming the scene key (``grains.file``), the file and the offending
row (CSV: rows count from 1 below the header) or grain (bed netCDF: its index along ``grain``).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from ..core.errors import SceneError
from ..kernels.state import COLUMNS, Grains
from .bedfile import read_bed


def read_grain_file(path: Path, key: str = "grains.file", length: float | None = None) -> Grains:
    """Read a CSV (``x,z,d,vx,vz,omega,fixed``) or a bed netCDF; refuse what cannot be simulated.

    Every value must be finite, every diameter positive and ``fixed`` 0 or 1; with ``length``
    (``domain.length`` [m]) also ``0 <= x < length``. A refusal is a SceneError of ``key`` naming the
    file, the row and the value.
    """
    path = Path(path)
    if not path.exists():
        raise SceneError(key, str(path), "expected an existing grain file (CSV or bed netCDF)")
    if path.suffix in (".nc", ".nc4", ".h5"):
        g = read_bed(path, key)
        try:
            with xr.open_dataset(path, engine="netcdf4") as ds:  # the flags as written (read_bed keeps != 0)
                fixed = np.asarray(ds["fixed"].values, dtype=float)
        except Exception as exc:
            raise SceneError(key, str(path), f"cannot be read as a bed netCDF ({type(exc).__name__}: {exc})") from None
        cols = {c: getattr(g, c) for c in COLUMNS[:-1]}
        _check_rows(cols, fixed, path, key, length, lambda i: f"grain {i}")
        return g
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
        where = _first_unreadable_row(path, header)
        raise SceneError(key, str(path), where or f"cannot be read as CSV ({type(exc).__name__}: {exc})") from None
    if data.size == 0:
        raise SceneError(key, str(path), "expected at least one grain row below the header")
    if data.shape[1] != len(header):
        raise SceneError(key, str(path), f"expected {len(header)} values per row")
    cols = {h: data[:, i] for i, h in enumerate(header)}
    _check_rows({c: cols[c] for c in COLUMNS[:-1]}, cols["fixed"], path, key, length, lambda i: f"row {i + 1}")
    g = Grains(*(np.asarray(cols[c], dtype=float) for c in COLUMNS[:-1]), cols["fixed"] != 0)
    return g


def _first_unreadable_row(path: Path, header: list) -> str | None:
    """What makes the first unreadable row of a CSV unreadable (rows counted from 1 below the header, blank
    lines and ``#`` comments skipped, as numpy reads them); None when no row is to blame."""
    try:
        lines = path.read_text().splitlines()[1:]
    except (OSError, UnicodeDecodeError):
        return None
    row = 0
    for line in lines:
        content = line.split("#")[0].strip()
        if not content:
            continue
        row += 1
        values = [v.strip() for v in content.split(",")]
        if len(values) != len(header):
            return f"row {row}: expected {len(header)} values, got {len(values)}"
        for name, v in zip(header, values):
            try:
                float(v)
            except ValueError:
                what = "fixed = 0 (mobile) or 1 (fixed)" if name == "fixed" else f"a number for {name}"
                return f"row {row}: expected {what}, got {json.dumps(v)}"
    return None


def _check_rows(cols: dict, fixed: np.ndarray, path: Path, key: str, length: float | None, where) -> None:
    """Refuse the first bad value of the file's columns, naming ``where(i)`` (its row or grain)."""
    for c in COLUMNS[:-1]:
        a = cols[c]
        bad = np.flatnonzero(~np.isfinite(a))
        if bad.size:
            raise SceneError(key, str(path), f"{where(bad[0])}: expected finite values, got {c} = {a[bad[0]]}")
    bad = np.flatnonzero((fixed != 0) & (fixed != 1))  # nan is neither
    if bad.size:
        raise SceneError(key, str(path), f"{where(bad[0])}: expected fixed = 0 (mobile) or 1 (fixed), "
                                         f"got fixed = {fixed[bad[0]]:g}")
    d = cols["d"]
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        raise SceneError(key, str(path), f"{where(bad[0])}: expected a positive diameter, got d = {d[bad[0]]} m")
    if length is not None:
        x = cols["x"]
        bad = np.flatnonzero((x < 0) | (x >= length))
        if bad.size:
            raise SceneError(key, str(path), f"{where(bad[0])}: expected 0 <= x < domain.length = {length} m, "
                                             f"got x = {x[bad[0]]}")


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
