"""Bed files: a settled bed as netCDF (grain arrays + the scene and sample key that made it)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from ..core.version import __version__
from ..kernels.state import COLUMNS, Grains
from ..core.errors import SceneError
from ..core.atomic import replacing

_UNITS = {"x": "m", "z": "m", "d": "m", "vx": "m/s", "vz": "m/s", "omega": "rad/s", "fixed": "1"}
_NAMES = {"x": "horizontal position", "z": "height of the centre", "d": "diameter", "vx": "horizontal velocity",
          "vz": "vertical velocity", "omega": "angular velocity about y", "fixed": "1 for a fixed grain"}


def write_bed(path, grains: Grains, scene, info: dict):
    """Write atomically (temporary file, then rename)."""
    path = Path(path)
    ds = xr.Dataset({c: ("grain", np.asarray(getattr(grains, c), dtype=np.int8 if c == "fixed" else float),
                         {"units": _UNITS[c], "long_name": _NAMES[c]}) for c in COLUMNS})
    ds.attrs.update({"title": "saltation settled bed", "saltation_version": __version__, "scene": scene.to_toml(),
                     **{k: v for k, v in info.items()}})
    with replacing(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4")


def read_bed(path, key: str = "grains.file") -> Grains:
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            missing = [c for c in COLUMNS if c not in ds]
            if missing:
                raise SceneError(key, str(path), f"expected a bed file with variables {','.join(COLUMNS)}; "
                                                 f"missing {','.join(missing)}")
            arrays = [np.asarray(ds[c].values, dtype=float) for c in COLUMNS[:-1]]
            fixed = np.asarray(ds["fixed"].values) != 0
    except SceneError:
        raise
    except Exception as exc:
        raise SceneError(key, str(path), f"cannot be read as a bed netCDF ({type(exc).__name__}: {exc})") from None
    return Grains(*arrays, fixed)
