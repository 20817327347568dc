"""Campaigns run: a miniature 2 x 2 study run on local processes and on a Dask LocalCluster, re-runs that skip
finished members and resume interrupted ones, the summary, the figures, the records and verify on its outputs."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from saltation.campaign import load_campaign, run_campaign
from saltation.campaign.executors import ProcessExecutor
from saltation.campaign.runner import Log
from saltation.core.paths import cache_dir
from saltation.core.errors import SceneError

from campaign_support import LONG, MINI, QUICK, WALL, _campaign_file, _campaign_of, FINDINGS_USE, cache, mini  # noqa: F401 (fixtures)


@pytest.fixture(scope="module")
def proc_run(cache, mini, tmp_path_factory):
    """The mini campaign on local processes, and a copy of its member outputs taken before any test changes
    the folder (the re-run and resume tests delete members): the reference those tests compare with."""
    folder = tmp_path_factory.mktemp("proc")
    report = run_campaign(mini, folder, workers=2)
    reference = tmp_path_factory.mktemp("proc-reference")
    for m in mini.members:
        (reference / m.file).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(folder / m.file, reference / m.file)
    return folder, report, reference


@pytest.fixture(scope="module")
def proc_dir(proc_run):
    return proc_run[:2]


@pytest.fixture(scope="module")
def proc_reference(proc_run):
    return proc_run[2]


@pytest.fixture(scope="module")
def dask_dir(cache, mini, proc_dir, tmp_path_factory):
    pytest.importorskip("distributed")
    folder = tmp_path_factory.mktemp("dask")
    report = run_campaign(mini, folder, dask="local", workers=2)
    return folder, report


def _events(folder, kind):
    return [r for r in Log(folder).read() if r["event"] == kind]


def test_campaign_members(mini):
    assert [d.name for d in mini.dims] == ["sigma_phi", "shields"]
    assert len(mini.members) == 4 and len({m.digest for m in mini.members}) == 4
    # one sample per sigma_phi, shared by its two Shields numbers
    samples = {m.params["sigma_phi"]: m.sample for m in mini.members}
    assert len(set(samples.values())) == 2
    assert all(m.sample == samples[m.params["sigma_phi"]] for m in mini.members)
    m = mini.members[3]
    assert m.scene.si["grains.size.sigma_phi"] == 0.5 and m.scene.si["flow.shields"] == 0.06
    assert m.scene.tree["run"]["progress"] is False and m.scene.si["grains.count"] == 40


def test_process_run_prepares_each_bed_once_before_its_members(proc_dir, mini, cache):
    folder, report = proc_dir
    assert not report["failed"] and len(report["done"]) == 4
    assert sorted(report["beds"]) == sorted({m.sample for m in mini.members})
    log = Log(folder).read()
    beds = [r["sample"] for r in log if r["event"] == "bed"]
    assert sorted(beds) == sorted(set(beds)) and len(beds) == 2  # each sample once
    sample_of = {m.digest: m.sample for m in mini.members}
    for i, rec in enumerate(log):
        if rec["event"] == "run":
            assert sample_of[rec["digest"]] in [r.get("sample") for r in log[:i] if r["event"] == "bed"]
    assert len(list((cache / "beds").glob("*.nc"))) == 2  # settled once each, then read from the cache
    for m in mini.members:
        with xr.open_dataset(folder / m.file) as ds:
            assert ds.attrs["complete"] == 1
            assert ds.attrs["shields"] == pytest.approx(m.params["shields"])
    index = json.loads((folder / "campaign.json").read_text())
    assert [m["digest"] for m in index["members"]] == [m.digest for m in mini.members]
    assert index["members"][2]["params"] == {"sigma_phi": 0.5, "shields": 0.03}


def test_summary_layout(proc_dir, mini):
    folder, _ = proc_dir
    with xr.open_dataset(folder / "summary.nc") as ds:
        assert ds["total_flux"].dims == ("sigma_phi", "shields", "window")
        assert list(ds["sigma_phi"].values) == [0.2, 0.5] and list(ds["shields"].values) == [0.03, 0.06]
        assert ds["flux_profile"].dims == ("sigma_phi", "shields", "window", "z")
        for name in ("d50_transport", "d50_bed", "flux_series", "wind_speed", "bed_volume_fraction",
                     "transport_fraction", "snapshot_x", "time_step", "steps", "wall_time_run"):
            assert name in ds, name
        for name in ds.variables:
            assert ds[name].attrs.get("units") is not None and ds[name].attrs.get("long_name"), name
        assert ds["run_complete"].values.tolist() == [[1, 1], [1, 1]]
        # one seed (the default, 1): a scalar coordinate; the ensemble variables are those of one member per cell
        assert "seed" not in ds.dims and int(ds["seed"]) == 1
        moves = ds["scaled_flux"].sel(window="steady").values > 1e-4
        assert ds["transports"].values.tolist() == moves.astype(float).tolist()
        assert ds["onset_fraction"].values.tolist() == moves.astype(float).tolist()
        assert ds["seeds_complete"].values.tolist() == [[1, 1], [1, 1]]
        mov = ds["total_flux_moving_mean"].sel(window="steady").values
        q = ds["total_flux"].sel(window="steady").values
        assert np.array_equal(mov, np.where(moves, q, np.nan), equal_nan=True)
        assert bool(ds["total_flux_moving_se"].isnull().all()) and bool(ds["total_flux_seed_se"].isnull().all())
        # the summary holds each member's own results
        for m in mini.members:
            at = ds.sel(sigma_phi=m.params["sigma_phi"], shields=m.params["shields"])
            assert str(at["run_digest"].values) == m.digest
            with xr.open_dataset(folder / m.file) as run:
                assert np.array_equal(at["total_flux"].values, run["total_flux"].values)
                assert np.array_equal(at["d50_transport"].values, run["d50_transport"].values, equal_nan=True)
                assert at["steps"] == run.attrs["steps"]
                assert np.array_equal(at["flux_series"].values[: run.sizes["time"]], run["flux"].values)
                # size fractions sum to one over the common bins
                assert float(at["bed_volume_fraction"].sum()) == pytest.approx(1.0)
                assert float(at["bed_grain_count"].sum()) == 40


@pytest.mark.slow  # a Dask LocalCluster start and the mini campaign again (~35 s)
def test_dask_local_cluster_gives_identical_summary(proc_dir, dask_dir):
    (pf, _), (df, report) = proc_dir, dask_dir
    assert not report["failed"] and len(report["done"]) == 4
    with xr.open_dataset(pf / "summary.nc") as a, xr.open_dataset(df / "summary.nc") as b:
        assert set(a.variables) == set(b.variables)
        compared = 0
        for name in a.variables:
            if name in WALL:
                continue
            x, y = a[name].values, b[name].values
            if x.dtype.kind in "OUS":
                assert np.array_equal(x, y), name
            else:
                assert np.array_equal(x, y, equal_nan=True), name
            compared += 1
        assert compared > 40
        assert float(np.nanmax(np.abs(a["total_flux"].values))) > 0  # something was transported


def test_rerun_does_no_work_and_redoes_a_deleted_member(proc_dir, proc_reference, mini, capsys):
    from saltation.campaign.records import record_path
    from saltation.campaign.summary import write_summary

    folder, _ = proc_dir
    runs_before = len(_events(folder, "run"))
    mtimes = {m.digest: (folder / m.file).stat().st_mtime_ns for m in mini.members}

    class NoWork:
        slots = 1

        def describe(self):
            return "nothing"

        def submit(self, *args, **kwargs):
            raise AssertionError("a complete member was submitted")

    report = run_campaign(mini, folder, executor=NoWork())
    assert report["done"] == [] and len(report["skipped"]) == 4
    assert len(_events(folder, "run")) == runs_before
    assert {m.digest: (folder / m.file).stat().st_mtime_ns for m in mini.members} == mtimes

    gone = mini.members[1]
    (folder / gone.file).unlink()
    report = run_campaign(mini, folder, executor=NoWork())  # its record still stands for it (campaign/records.py)
    assert report["done"] == [] and len(report["skipped"]) == 4
    record_path(folder, gone.digest).unlink()  # without output and record it is run again
    with ProcessExecutor(1) as ex:
        report = run_campaign(mini, folder, executor=ex, summary=False)
    assert record_path(folder, gone.digest).is_file()  # written as the member finished, not by the summary
    write_summary(folder)
    assert [m.digest for m in report["done"]] == [gone.digest] and len(report["skipped"]) == 3
    new = _events(folder, "run")[runs_before:]
    assert [r["digest"] for r in new] == [gone.digest]
    for m in mini.members:
        if m is not gone:
            assert (folder / m.file).stat().st_mtime_ns == mtimes[m.digest]
    # the member re-run gives the same results as its first run (the copy taken before it was deleted)
    with xr.open_dataset(folder / gone.file) as a, xr.open_dataset(proc_reference / gone.file) as b:
        assert a.attrs["complete"] == 1 and a.attrs["steps"] == b.attrs["steps"] > 0
        for name in b.data_vars:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name

    from saltation.cli import main

    assert main(["campaign", "status", str(folder)]) == 0
    assert "4/4 done, 0 left" in capsys.readouterr().out


def test_interrupted_member_resumes_from_its_checkpoints(proc_dir, proc_reference, mini):
    from saltation import build_simulation
    from saltation.io import checkpoint
    from saltation.io.bedfile import read_bed
    from saltation.io.netcdf import NetCDFWriter, write_dataset

    from saltation.campaign.records import record_path

    folder, _ = proc_dir
    m = mini.members[2]
    out = folder / m.file
    out.unlink()
    record_path(folder, m.digest).unlink(missing_ok=True)  # a record would stand for the member
    run_folder = out.with_name(out.name + ".checkpoints")
    # a run that stopped at 2.5 ms: checkpoints every 1 ms, its output so far marked incomplete
    sim = build_simulation(m.scene, grains=read_bed(folder / "beds" / f"{m.sample}.nc"), progress=False)
    checkpoint.write_run_info(run_folder, m.scene, out)
    sim.observers.append(checkpoint.CheckpointWriter(m.scene.si["output.checkpoint_interval"], run_folder,
                                                     NetCDFWriter(out)))
    sim.run(duration=2.5e-3)
    write_dataset(sim.dataset(complete=False), out)
    newest = max(run_folder.glob("checkpoint_*.npz")).name
    step = int(newest.split("_")[1].split(".")[0])

    with ProcessExecutor(1) as ex:
        report = run_campaign(mini, folder, executor=ex)
    assert [x.digest for x in report["done"]] == [m.digest]
    rec = _events(folder, "run")[-1]
    assert rec["digest"] == m.digest and rec["resumed_from_s"] == pytest.approx(step * sim.dt)
    assert not run_folder.exists()
    # the resumed member gives the same results as its uninterrupted first run
    with xr.open_dataset(out) as a, xr.open_dataset(proc_reference / m.file) as b:
        assert a.attrs["complete"] == 1 and a.attrs["steps"] == b.attrs["steps"] > 0
        for name in b.data_vars:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_figures_command_writes_all_eight(proc_dir, tmp_path):
    folder, _ = proc_dir
    figdir = tmp_path / "figs"
    r = subprocess.run([sys.executable, "-m", "saltation", "campaign", "figures", str(folder), "-o", str(figdir)],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=LONG)
    assert r.returncode == 0, r.stderr
    for n in range(1, 9):
        png = list(figdir.glob(f"fig{n}_*.png"))
        pdf = list(figdir.glob(f"fig{n}_*.pdf"))
        assert len(png) == 1 and len(pdf) == 1, n
        assert png[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert pdf[0].read_bytes()[:5] == b"%PDF-"
        assert png[0].stat().st_size > 10_000


def test_findings_on_the_campaign_summary(proc_dir):
    """The synthetic summaries above have the real one's layout; on the real one every finding is measured,
    and the Theta = 0.01 one (the nearest Theta of the mini campaign: 0.03) quotes its steady Q as written."""
    from saltation.studies.paper.findings import measure

    folder, _ = proc_dir
    with xr.open_dataset(folder / "summary.nc") as ds:
        for name, dims in FINDINGS_USE.items():
            assert ds[name].dims == dims, name
        assert list(ds["window"].values) == ["transient", "steady"]
        q = ds["total_flux"].sel(window="steady", shields=0.03).values
    rows = measure(folder)
    assert len(rows) == 5 and all(isinstance(r["agree"], bool) and r["measured"] and r["why"] for r in rows)
    assert rows[4]["measured"].startswith("steady Q at Theta = 0.03: " + ", ".join(f"{v:.2e}" for v in q)
                                          + " m^2/s (sigma_phi = 0.2, 0.5)")


def _same_summary(a, b, rtol):
    """Every data variable of ``a`` equals that of ``b``: the same NaN pattern, values within ``rtol``."""
    assert set(a.data_vars) == set(b.data_vars)
    for name in a.data_vars:
        x, y = a[name], b[name].transpose(*a[name].dims)
        if x.dtype.kind in "fc":
            assert np.array_equal(np.isnan(x.values), np.isnan(y.values)), name
            np.testing.assert_allclose(x.values, y.values, rtol=rtol, atol=0, equal_nan=True, err_msg=name)
        else:
            assert np.array_equal(x.values, y.values), name


def test_records_stand_in_for_the_outputs(cache, proc_dir, proc_reference, mini, tmp_path):
    """A summary writes one record per member, each a small fraction of its output. Without the outputs, the
    records make the same summary within their 32-bit rounding (6e-8; 1e-6 allowed for values that are sums or
    differences of rounded ones); half outputs, half records, the same again; and the campaign counts a member
    with a record as complete: nothing is run again, status says done."""
    from saltation.campaign.records import has_record, record_path
    from saltation.campaign.runner import status
    from saltation.campaign.summary import build_summary

    folder = tmp_path / "study"  # the campaign's index and its first outputs (other tests change proc_dir's)
    shutil.copytree(proc_reference, folder)
    shutil.copy2(proc_dir[0] / "campaign.json", folder / "campaign.json")
    full = build_summary(folder)
    for m in mini.members:
        rec = record_path(folder, m.digest)
        assert has_record(folder, m.digest)
        assert rec.stat().st_size < (folder / m.file).stat().st_size  # paper members: ~3 % (docs/campaigns.md)
    first = mini.members[0]
    shutil.rmtree(folder / "runs" / f"{first.digest}.nc.checkpoints", ignore_errors=True)
    (folder / first.file).unlink()
    _same_summary(full, build_summary(folder), rtol=1e-6)  # one member from its record
    shutil.rmtree(folder / "runs")
    _same_summary(full, build_summary(folder), rtol=1e-6)  # every member from its record
    report = run_campaign(mini, folder, workers=1)
    assert report["done"] == [] and len(report["skipped"]) == len(mini.members)
    assert {r["state"] for r in status(folder)} == {"done"}
    assert not (folder / first.file).exists()


def test_light_records_leave_out_the_grains_and_the_wind_series(proc_dir, tmp_path):
    """A member of another seed than 1 keeps everything but the variables over grains and wind records (NaN in a
    summary made from it); its diameter bins join those of the others with zero fractions outside its grains."""
    import xarray as xr

    from saltation.campaign.records import is_light, read_record, write_record
    from saltation.campaign.summary import _on_bins, diameter_bins, reduce_run

    assert is_light({"seed": 2}) and not is_light({"seed": 1}) and not is_light({"sigma_phi": 0.5})
    folder, _ = proc_dir
    index = json.loads((folder / "campaign.json").read_text())
    m = index["members"][0]
    with xr.open_dataset(folder / m["file"], engine="netcdf4") as run:
        d = run["grain_diameter"].values[run["grain_fixed"].values == 0]
        own = diameter_bins(d.min(), d.max())
        part = reduce_run(run, own)
    write_record(part, tmp_path / "light.nc", {"scene": "x", "shields": 0.03}, light=True)
    rec = read_record(tmp_path / "light.nc")
    assert "grain" not in rec.dims and "wind_record" not in rec.dims
    assert "bed_x" not in rec and "wind_speed" not in rec and "wind_speed_mean" not in rec
    assert "flux_profile" in rec and "d50_transport_profile" in rec and "transport_fraction" in rec
    np.testing.assert_allclose(rec["flux_profile"].values, part["flux_profile"].values, rtol=6e-8)
    assert rec["total_flux"].dtype == np.float64
    wide = diameter_bins(0.5 * d.min(), 2.0 * d.max())
    on = _on_bins(rec, np.sqrt(wide[:-1] * wide[1:]))
    assert on.sizes["diameter"] == wide.size - 1 > rec.sizes["diameter"]
    assert float(on["bed_volume_fraction"].sum()) == pytest.approx(1.0, rel=1e-6)
    assert np.all(np.isfinite(on["bed_grain_count"].values))


def test_records_command_writes_only_the_missing_records(proc_dir, proc_reference, tmp_path, capsys):
    """``saltation campaign records DIR``: one record per complete member without one (on its own diameter bins),
    none for a member that has one; a summary made from those records alone equals the one from the outputs
    within the 32-bit rounding."""
    from saltation.campaign.records import has_record
    from saltation.campaign.summary import build_summary
    from saltation.cli import main

    folder = tmp_path / "study"
    shutil.copytree(proc_reference, folder)
    shutil.copy2(proc_dir[0] / "campaign.json", folder / "campaign.json")
    index = json.loads((folder / "campaign.json").read_text())
    assert main(["campaign", "records", str(folder)]) == 0
    assert len(capsys.readouterr().out.split()) == len(index["members"])
    assert all(has_record(folder, m["digest"]) for m in index["members"])
    from saltation.campaign.records import read_record, record_path

    m = index["members"][0]
    with xr.open_dataset(folder / m["file"]) as run:  # the record names the compiled step that made the member
        assert read_record(record_path(folder, m["digest"])).attrs["compiled_step"] == run.attrs["compiled_step"] != ""
    assert main(["campaign", "records", str(folder)]) == 0 and capsys.readouterr().out == ""
    full = build_summary(folder)  # from the outputs
    shutil.rmtree(folder / "runs")
    _same_summary(full, build_summary(folder), rtol=1e-6)


def test_verify_reruns_a_member_and_finds_it_identical_or_names_what_differs(proc_dir, tmp_path, capsys):
    """``saltation campaign verify DIR``: from the index and the records alone, the cheapest member is run again
    with this engine and its record compared bit for bit (wall times aside): identical here (the same engine); a
    stored record changed in one value is named, with its difference, and the exit status is 1."""
    from saltation.campaign.records import read_record, record_path
    from saltation.campaign.verify import select_members
    from saltation.cli import main

    folder = tmp_path / "kept"
    folder.mkdir()
    shutil.copy2(proc_dir[0] / "campaign.json", folder / "campaign.json")
    shutil.copytree(proc_dir[0] / "records", folder / "records")
    work = tmp_path / "work"
    assert main(["campaign", "verify", str(folder), "--work", str(work)]) == 0
    out = capsys.readouterr().out
    assert out.count("identical") == 1 and "DIFFERENT" not in out
    (m,) = select_members(load_campaign(work / "campaign.toml"), folder, None)
    assert m.label in out and m.digest in out
    path = record_path(folder, m.digest)
    rec = read_record(path).load()
    assert np.nanmax(np.abs(rec["total_flux"].values)) > 0.0
    rec["total_flux"] = rec["total_flux"] * (1 + 1e-3)
    path.unlink()
    rec.to_netcdf(path)
    assert main(["campaign", "verify", str(folder), "--work", str(work)]) == 1  # the run in `work` is reused
    out = capsys.readouterr().out
    assert "DIFFERENT: total_flux" in out and "identical" not in out
    assert main(["campaign", "verify", str(folder), "--member", "sigma_phi=0.7"]) == 2  # no such member: refused
    assert "--member" in capsys.readouterr().err


def test_verify_compares_statistically_a_record_of_another_machine_kind(proc_dir, tmp_path, capsys, monkeypatch):
    """A record made on another kind of machine (numpy's SIMD targets there are not this one's) is checked
    statistically: the member's cell is run again and each statistic's mean compared by Welch's t-test; the report
    says so, and names the targets to switch off here when that would make the check bitwise. Here the engine and
    the machine are in fact the same, so the values are identical and agree (p = 1); a kept value changed by 1e-3
    with one seed on each side can be tested by nothing, and does not pass."""
    from saltation.campaign import verify as verify_mod
    from saltation.campaign.records import read_record, record_path
    from saltation.campaign.verify import select_members
    from saltation.cli import main
    from saltation.core.machine import machine_kind

    folder = tmp_path / "kept"
    folder.mkdir()
    shutil.copy2(proc_dir[0] / "campaign.json", folder / "campaign.json")
    shutil.copytree(proc_dir[0] / "records", folder / "records")
    work = tmp_path / "work"
    (m,) = select_members(_campaign_of(folder), folder, None)
    assert read_record(record_path(folder, m.digest)).attrs["machine_cpu"] == machine_kind()["machine_cpu"]
    other_cpu = {**machine_kind(), "machine_cpu": "another-cpu"}  # the CPU's name alone: still one kind
    monkeypatch.setattr(verify_mod, "machine_kind", lambda: other_cpu)
    assert main(["campaign", "verify", str(folder), "--work", str(work)]) == 0
    out = capsys.readouterr().out
    assert "checked bit for bit, on the machine kind that made it" in out and "here another-cpu" in out
    assert "identical" in out and "NPY_DISABLE_CPU_FEATURES" not in out
    other = {**machine_kind(), "machine_simd": machine_kind()["machine_simd"] + " EXTRA_TARGET"}
    monkeypatch.setattr(verify_mod, "machine_kind", lambda: other)
    assert main(["campaign", "verify", str(folder), "--work", str(work), "--seeds", "1"]) == 0
    out = capsys.readouterr().out
    assert "checked statistically" in out and "another machine kind" in out and "AGREE" in out
    assert "total_flux" in out and "p = 1" in out
    assert 'NPY_DISABLE_CPU_FEATURES="EXTRA_TARGET"' in out
    monkeypatch.undo()
    assert main(["campaign", "verify", str(folder), "--work", str(work), "--mode", "bitwise"]) == 0
    assert "checked bit for bit, on the machine kind that made it" in capsys.readouterr().out
    path = record_path(folder, m.digest)
    rec = read_record(path).load()
    rec["total_flux"] = rec["total_flux"] * (1 + 1e-3)
    path.unlink()
    rec.to_netcdf(path)
    assert main(["campaign", "verify", str(folder), "--work", str(work), "--mode", "statistical", "--seeds", "1"]) == 1
    assert "DISAGREE" in capsys.readouterr().out


def test_a_study_plugs_in_by_import_path(proc_dir, proc_reference, tmp_path):
    """A campaign file names a study by import path: its names of the dimensions are the index's; a summary built
    for it has its variable and its scalar coordinate and none of the paper's statistics, and so has one for no
    study ("none") but the seed; an unknown study is one SceneError naming campaign.study."""
    from campaign_helpers import ToyStudy
    from saltation.campaign.study import load_study
    from saltation.campaign.summary import build_summary

    path = tmp_path / "toy.toml"
    path.write_text(MINI.read_text().replace('description = ', 'study = "campaign_helpers:ToyStudy"\ndescription = '))
    toy = load_campaign(path, check=False)
    assert toy.study == "campaign_helpers:ToyStudy" and toy.index()["study"] == toy.study
    assert [d.name for d in toy.dims] == ["width", "shields"] and toy.dims[0].long_name == "the toy's name for sigma_phi"
    assert [m.digest for m in toy.members] == [m.digest for m in load_campaign(MINI, check=False).members]
    assert isinstance(load_study("campaign_helpers:ToyStudy"), ToyStudy)
    folder = tmp_path / "study"
    shutil.copytree(proc_reference, folder)
    shutil.copy2(proc_dir[0] / "campaign.json", folder / "campaign.json")
    ds = build_summary(folder, study="campaign_helpers:ToyStudy")
    assert ds.attrs["study"] == "campaign_helpers:ToyStudy" and "onset_fraction" not in ds
    assert float(ds["largest_flux"]) == float(ds["total_flux"].sel(window="steady").max())
    assert float(ds["duration"]) == pytest.approx(4e-3) and ds["duration"].attrs["scene_key"] == "run.duration"
    assert int(ds["seed"]) == 1 and "sigma_phi" in ds.dims
    bare = build_summary(folder, study="none")
    assert bare.attrs["study"] == "none" and "transports" not in bare and "largest_flux" not in bare
    assert int(bare["seed"]) == 1
    assert "transports" in build_summary(folder)  # the index's study: the paper's (the mini campaign names none)
    path.write_text(MINI.read_text().replace('description = ', 'study = "no-such-study"\ndescription = '))
    with pytest.raises(SceneError) as err:
        load_campaign(path, check=False)
    assert err.value.path == "campaign.study" and "paper" in err.value.expected
