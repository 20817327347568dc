"""Member records: a finished member reduced to what ``summary.nc`` holds of it, small enough to keep.

A member's output (docs/output.md) is about 10 MB: 500 wind and volume-fraction profiles and 50 grain
snapshots. The summary keeps about 1 % of it (:func:`.summary.reduce_run`). A *record* is that
reduction of one member, written as ``DIR/records/<digest>.nc`` when the summary is built
(``saltation campaign summary DIR``, and at the end of ``saltation campaign run``). The campaign
treats a member with a record as complete, so a folder that holds only ``campaign.json`` and
``records/`` (a few MB for the 126 runs of ``paper``) can be kept, copied to another machine, and
run on: the runs already made are not run again, the summary is rebuilt from the records and the
new outputs, and an ensemble may span machines that do not share their ``runs/``.

What a record keeps:

- every variable of the summary, on the diameter bins of its own grains (bins of :data:`.summary.BIN_WIDTH_PHI`
  on the common lattice of :func:`.summary.diameter_bins`; the summary joins them onto the bins of all
  members, with 0 for the size fractions and counts outside a member's range, which is what the
  histogram over all bins gives);
- stored in 32-bit floats (compressed) for the arrays over heights, grains, records and diameters: a
  relative rounding of 6e-8, far below any error bar of a campaign; scalars in 64 bits;
- for the members whose seed is not the scene's default seed 1 ("light" records): not the variables
  over grains (the settled bed, the last snapshot), not the thinned wind-profile series and not the
  wind and volume-fraction profiles (:data:`LIGHT_PROFILES`), which only the figures of one member per
  cell use (the first complete seed: seed 1) and no statistic; NaN in a summary built from light
  records. A full record of a paper member is about 270 kB, a light one about 45 kB (its output: 10 MB).

A summary built from the full outputs is the same as before records existed (the outputs are reduced
in 64 bits as always); one built from records differs from it by that rounding, and by the NaN of the
light records.

    >>> from saltation.campaign.records import record_path  # doctest: +SKIP
    >>> record_path("runs/paper", "1dbb6ac87d4444bc7327")  # doctest: +SKIP
    PosixPath('runs/paper/records/1dbb6ac87d4444bc7327.nc')
"""

from __future__ import annotations

import math
from pathlib import Path

import netCDF4
import numpy as np
import xarray as xr

from ..core.atomic import replacing
from ..io.runfile import output_complete

#: The records' folder inside a campaign folder.
RECORDS = "records"
#: Dimensions whose variables a light record leaves out.
LIGHT_DROPS = ("grain", "wind_record")
#: The wind and volume-fraction profiles, which a light record leaves out too (no statistic and no figure reads
#: them beyond the first seed).
LIGHT_PROFILES = ("wind_speed_mean", "volume_fraction_mean", "initial_wind_speed", "final_wind_speed")
#: Arrays of at least this many values are stored as compressed 32-bit floats.
SMALL = 64


def record_path(folder, digest: str) -> Path:
    """``folder/records/<digest>.nc``."""
    return Path(folder) / RECORDS / f"{digest}.nc"


def has_record(folder, digest: str) -> bool:
    """True when the member ``digest`` has a readable record in ``folder``."""
    path = record_path(folder, digest)
    if not path.is_file():
        return False
    try:  # the header's attribute only (netCDF4 directly: a sixth of the time of opening it with xarray)
        with netCDF4.Dataset(path, "r") as nc:
            return int(getattr(nc, "record", 0)) == 1
    except Exception:
        return False


def member_complete(folder, member: dict | object) -> bool:
    """A member (an index entry of ``campaign.json`` or a :class:`.spec.Member`) is complete when its output
    is complete or it has a record."""
    file = member["file"] if isinstance(member, dict) else member.file
    digest = member["digest"] if isinstance(member, dict) else member.digest
    return output_complete(Path(folder) / file) or has_record(folder, digest)


def is_light(coords: dict) -> bool:
    """A member's record is light unless it has no seed or the scene's default seed 1."""
    seed = coords.get("seed")
    return seed is not None and int(seed) != 1


def write_record(part: xr.Dataset, path, attrs: dict, light: bool) -> Path:
    """Write the reduction ``part`` of one member (from :func:`.summary.reduce_run`) as a record, atomically."""
    ds = part.copy()
    if light:
        ds = ds.drop_vars([v for v in ds.data_vars if any(d in ds[v].dims for d in LIGHT_DROPS)
                           or v in LIGHT_PROFILES])
        ds = ds.drop_dims([d for d in LIGHT_DROPS if d in ds.dims])
    ds["window"] = ds["window"].astype(str)
    ds.attrs = {**{k: v for k, v in attrs.items() if v is not None}, "record": 1, "light": int(light)}
    for var in ds.variables.values():
        var.encoding = {}  # a part read from a file carries that file's encoding
    encoding = {}
    for name in ds.data_vars:
        if ds[name].size >= SMALL:  # small ones stay contiguous: a chunked, filtered variable costs kilobytes
            encoding[name] = {"zlib": True, "complevel": 6, "shuffle": True,
                              **({"dtype": "float32"} if ds[name].dtype == np.float64 else {})}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)
    return path


def read_record(path) -> xr.Dataset:
    """A record as the summary's reduction of its member: 64-bit floats, ``window`` as objects, its attributes.

    A record as :func:`write_record` writes it is read with netCDF4 directly (a third of the time xarray's decoding
    takes per file, which a summary of hundreds of records pays for each); any file that needs CF decoding (an
    attribute on a variable, a fill value that is not NaN, an integer with a fill value, characters) is read
    through xarray, with the same result."""
    ds = _plain_record(path)
    if ds is None:
        with xr.open_dataset(path, engine="netcdf4") as ds:
            ds = ds.load()
        for name in ds.data_vars:
            if ds[name].dtype == np.float32:
                ds[name] = ds[name].astype(np.float64)
    return ds.assign_coords(window=np.asarray(ds["window"].values, dtype=object))


def _plain_record(path) -> xr.Dataset | None:
    """The record ``path`` read without CF decoding, or None when a variable would need it (then xarray reads it)."""
    with netCDF4.Dataset(path, "r") as nc:
        if nc.groups or "coordinates" in nc.ncattrs():
            return None
        coords, data = {}, {}
        for name, var in nc.variables.items():
            attrs = var.ncattrs()
            if any(a != "_FillValue" for a in attrs):
                return None
            kind = np.dtype(var.dtype).kind if var.dtype is not str else "O"
            if kind not in "fiuO":
                return None
            if attrs:  # xarray masks the fill value: NaN is NaN already; anything else needs that
                fill = var.getncattr("_FillValue")
                if kind != "f" or not math.isnan(float(fill)):
                    return None
            var.set_auto_maskandscale(False)
            values = np.asarray(var[...], dtype=object if kind == "O" else None)
            if var.dimensions == (name,):  # a dimension's own variable: its index coordinate
                coords[name] = (var.dimensions, values)
            else:  # the data in 64 bits, as the summary computes (the coordinates as stored, as xarray reads them)
                data[name] = (var.dimensions, values.astype(np.float64) if kind == "f" else values)
        attrs = {k: nc.getncattr(k) for k in nc.ncattrs()}
    return xr.Dataset(data, coords=coords, attrs=attrs)
