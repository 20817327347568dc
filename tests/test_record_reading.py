"""A record is read with netCDF4 directly and put on the summary's bins by numpy (campaign/records.py: read_record,
campaign/summary.py: _on_bins); both give exactly the Dataset that xarray's CF decoding and reindexing give, which
this test computes on its own from kept records of every kind (full and light, the paper's, the outflow scene's,
the turbulence study's)."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from saltation.campaign import records
from saltation.campaign.summary import BIN_WIDTH_PHI, SIZE_COUNTS, _on_bins, diameter_bins

ROOT = Path(__file__).resolve().parents[1]
#: a few records of each kept campaign that holds full (seed 1) and light ones
KEPT = sorted(p for folder in ("paper", "armouring-probe", "turbulence-langevin-seeds", "sleeping")
              for p in sorted((ROOT / "results" / folder / "records").glob("*.nc"))[:6])


def by_xarray(path) -> xr.Dataset:
    """The record as xarray decodes it, floats of the data in 64 bits, ``window`` as objects."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    for name in ds.data_vars:
        if ds[name].dtype == np.float32:
            ds[name] = ds[name].astype(np.float64)
    return ds.assign_coords(window=np.asarray(ds["window"].values, dtype=object))


def same(a: xr.Dataset, b: xr.Dataset, ordered: bool = True) -> None:
    """Identical, with the same dtypes and attribute types (and, if ``ordered``, the variables in the same order)."""
    xr.testing.assert_identical(a, b)
    assert (list if ordered else sorted)(a.variables) == (list if ordered else sorted)(b.variables)
    assert all(a[v].dtype == b[v].dtype and a[v].dims == b[v].dims for v in a.variables)
    assert {k: type(v) for k, v in a.attrs.items()} == {k: type(v) for k, v in b.attrs.items()}


def test_the_kept_records_are_read_as_xarray_decodes_them():
    assert len(KEPT) >= 20
    lights = set()
    for path in KEPT:
        assert records._plain_record(path) is not None, f"{path.name} fell back to xarray"
        rec = records.read_record(path)
        same(by_xarray(path), rec)
        assert rec["total_flux"].dtype == np.float64  # stored in 32 bits where it is an array, computed in 64
        lights.add(int(rec.attrs["light"]))
        assert records.has_record(path.parent.parent, path.stem)
    assert lights == {0, 1}


def test_a_record_that_needs_cf_decoding_is_read_through_xarray(tmp_path):
    path = KEPT[0]
    ds = by_xarray(path)
    ds["total_flux"].attrs["units"] = "kg m-1 s-1"  # an attribute on a variable: xarray's decoding applies
    ds["window"] = ds["window"].astype(str)
    odd = tmp_path / "odd.nc"
    ds.to_netcdf(odd, engine="netcdf4")
    assert records._plain_record(odd) is None
    same(by_xarray(odd), records.read_record(odd))
    assert records.read_record(odd)["total_flux"].attrs == {"units": "kg m-1 s-1"}


def test_a_damaged_or_foreign_file_is_no_record(tmp_path):
    folder = tmp_path / "c"
    (folder / "records").mkdir(parents=True)
    (folder / "records" / "aa.nc").write_bytes(KEPT[0].read_bytes()[:5000])
    xr.Dataset({"x": ("t", [1.0])}).to_netcdf(folder / "records" / "bb.nc")
    assert not records.has_record(folder, "aa")  # truncated
    assert not records.has_record(folder, "bb")  # no record attribute
    assert not records.has_record(folder, "cc")  # absent


def on_bins_by_reindex(part: xr.Dataset, centres: np.ndarray) -> xr.Dataset:
    """The record's bins on the lattice by xarray: matched to the nearest centre, NaN elsewhere, 0 for the size
    counts (NaN in a row with no flux at all)."""
    near = np.abs(centres[None, :] - part["diameter"].values[:, None]).argmin(axis=1)
    part = part.assign_coords(diameter=centres[near])
    out = part.reindex(diameter=centres)
    for name in SIZE_COUNTS:
        if name in out:
            out[name] = part[name].reindex(diameter=centres, fill_value=0.0).where(
                ~part[name].isnull().all("diameter"))
    return out


@pytest.mark.parametrize("path", KEPT[::3], ids=lambda p: f"{p.parent.parent.name}-{p.stem[:6]}")
def test_a_record_goes_on_the_summary_bins_as_reindex_puts_it(path):
    rec = records.read_record(path)
    part = rec.copy()
    part.attrs = {}
    # a lattice wider than the record's own bins on both sides
    edges = diameter_bins(0.5 * float(rec.attrs["d_min"]), 2.0 * float(rec.attrs["d_max"]), BIN_WIDTH_PHI)
    centres = np.sqrt(edges[:-1] * edges[1:])
    assert centres.size > rec.sizes["diameter"] + 4
    got = _on_bins(part, centres)
    same(on_bins_by_reindex(part, centres), got, ordered=False)  # reindex puts the coordinates first
    inside = np.isin(got["diameter"].values, centres[np.abs(centres[:, None] - rec["diameter"].values).min(1)
                                                     < 1e-6 * centres])
    counts = [n for n in SIZE_COUNTS if n in got and not got[n].isnull().all()]
    assert counts and all(float(got[n].isel(diameter=~inside).sum()) == 0.0 for n in counts)


@pytest.mark.parametrize("folder", ["armouring-probe", "turbulence-langevin-seeds"])
def test_a_summary_of_records_is_the_one_xarray_alone_builds(folder, monkeypatch):
    from saltation.campaign import summary

    fast = summary.build_summary(ROOT / "results" / folder)
    monkeypatch.setattr(summary, "read_record", by_xarray)
    monkeypatch.setattr(summary, "_scattered_on_bins", lambda *args: None)
    same(summary.build_summary(ROOT / "results" / folder), fast)
