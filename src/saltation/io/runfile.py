"""Reading a run file back: the netCDF of ``saltation run`` (docs/output.md), checked before use.

The post-processing commands (``saltation plot``, ``animate``, ``export-vtk``) open their input
with :func:`open_run`, which turns a missing file, a file that is not netCDF, a netCDF that is
not a run (a bed file, say) and a run without the records a command needs into one
:class:`RunFileError` with a one-line message.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import netCDF4
import xarray as xr

from ..core.errors import SaltationError, _show

#: the variables every run file has, whatever the observers (the engine's and FluxAverages' outputs)
CORE = ("grain_diameter", "grain_fixed", "grain_flux", "total_flux", "flux_profile", "d50_transport",
        "d50_transport_profile", "d50_bed", "window_start", "window_end", "window_length")
#: the records of the snapshot recorder
SNAPSHOTS = ("snapshot_time", "grain_x", "grain_z", "grain_vx", "grain_vz", "grain_omega")
#: the records of the profile recorder
PROFILES = ("wind_speed", "volume_fraction", "flux")


class RunFileError(SaltationError, ValueError):
    """A file given as a run file cannot be used: ``"PATH": expected ...``."""

    def __init__(self, path, expected: str):
        self.path = str(path)
        super().__init__(f"{_show(str(path))}: {expected}")


def open_run(path, need=()) -> xr.Dataset:
    """The run file at ``path``, loaded into memory (the file is closed again).

    ``need`` names the variables the caller cannot do without (e.g. :data:`SNAPSHOTS`).
    """
    path = Path(path)
    if not path.exists():
        raise RunFileError(path, "expected an existing run file (no such file)")
    if not path.is_file():
        raise RunFileError(path, "expected a run file, not a folder")
    try:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
    except Exception as exc:  # netCDF4 / HDF5 say "unknown file format" etc. in many ways
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise RunFileError(path, f"expected a netCDF run file written by saltation run ({reason})") from None
    title = str(ds.attrs.get("title", ""))
    missing_core = [v for v in CORE if v not in ds.variables]
    if not title.startswith("saltation run") or missing_core:
        what = f'title "{title}"' if title else "no title"
        raise RunFileError(path, f"expected a run file written by saltation run (title \"saltation run\"); "
                                 f"this netCDF has {what}")
    missing = [v for v in need if v not in ds.variables]
    if missing:
        raise RunFileError(path, f"expected the variables {', '.join(missing)} in the run file (the run had "
                                 "no recorder for them)")
    return ds


def scene_value(ds: xr.Dataset, dotted: str, dimension: str) -> float:
    """An SI value of the scene stored in the run file, e.g. ``scene_value(ds, "domain.length", "[length]")``."""
    from ..core.units import to_si

    node = tomllib.loads(ds.attrs["scene"])
    for part in dotted.split("."):
        node = node[part]
    return to_si(node, dimension)


def output_complete(path) -> bool:
    """True when ``path`` is a readable run output with the attribute ``complete = 1``."""
    path = Path(path)
    if not path.is_file():
        return False
    try:
        with netCDF4.Dataset(path) as nc:
            return int(getattr(nc, "complete", 0)) == 1
    except Exception:
        return False


def output_progress(path) -> float | None:
    """Simulated time an incomplete output goes up to, or None."""
    try:
        with netCDF4.Dataset(path) as nc:
            return float(getattr(nc, "simulated_time_s"))
    except Exception:
        return None
