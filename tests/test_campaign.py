"""Campaigns: a miniature 2 x 2 study run on local processes and on a Dask LocalCluster, re-runs that skip
finished members and resume interrupted ones, the summary, the figures and the errors."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from saltation.campaign import load_campaign, run_campaign
from saltation.campaign.executors import ProcessExecutor
from saltation.campaign.runner import Log
from saltation.core.paths import cache_dir
from saltation.core.errors import SceneError

MINI = Path(__file__).parent / "data" / "mini_campaign.toml"
WALL = ("wall_time_run", "wall_time_initial_flow", "wall_time_checkpoints")


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A fresh bed cache (so every bed is settled here) that shares the compiled steps of the real cache."""
    real = cache_dir() / "numba"
    real.mkdir(parents=True, exist_ok=True)
    root = tmp_path_factory.mktemp("cache")
    (root / "numba").symlink_to(real, target_is_directory=True)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("SALTATION_CACHE", str(root))  # inherited by the spawned workers
        yield root


@pytest.fixture(scope="module")
def mini():
    return load_campaign(MINI)


@pytest.fixture(scope="module")
def proc_dir(cache, mini, tmp_path_factory):
    folder = tmp_path_factory.mktemp("proc")
    report = run_campaign(mini, folder, workers=2)
    return folder, report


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
    paper = load_campaign("paper")
    assert [len(d.values) for d in paper.dims] == [6, 7]
    assert len({m.sample for m in paper.members}) == 6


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


def test_rerun_does_no_work_and_redoes_a_deleted_member(proc_dir, dask_dir, mini, capsys):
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
    with ProcessExecutor(1) as ex:
        report = run_campaign(mini, folder, executor=ex)
    assert [m.digest for m in report["done"]] == [gone.digest] and len(report["skipped"]) == 3
    new = _events(folder, "run")[runs_before:]
    assert [r["digest"] for r in new] == [gone.digest]
    for m in mini.members:
        if m is not gone:
            assert (folder / m.file).stat().st_mtime_ns == mtimes[m.digest]
    # the member re-run gives the same results as the same member run on the Dask cluster
    with xr.open_dataset(folder / gone.file) as a, xr.open_dataset(dask_dir[0] / gone.file) as b:
        for name in ("grain_flux", "flux_profile", "wind_speed", "grain_x"):
            assert np.array_equal(a[name].values, b[name].values), name

    from saltation.cli import main

    assert main(["campaign", "status", str(folder)]) == 0
    assert "4/4 done, 0 left" in capsys.readouterr().out


def test_interrupted_member_resumes_from_its_checkpoints(proc_dir, dask_dir, mini):
    from saltation import build_simulation
    from saltation.io import checkpoint
    from saltation.io.bedfile import read_bed
    from saltation.io.netcdf import NetCDFWriter, write_dataset

    folder, _ = proc_dir
    m = mini.members[2]
    out = folder / m.file
    out.unlink()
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
    with xr.open_dataset(out) as a, xr.open_dataset(dask_dir[0] / m.file) as b:
        assert a.attrs["complete"] == 1 and a.attrs["steps"] == b.attrs["steps"]
        for name in b.data_vars:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_figures_command_writes_all_eight(proc_dir, tmp_path):
    folder, _ = proc_dir
    figdir = tmp_path / "figs"
    r = subprocess.run([sys.executable, "-m", "saltation", "campaign", "figures", str(folder), "-o", str(figdir)],
                       capture_output=True, text=True, env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 0, r.stderr
    for n in range(1, 9):
        png = list(figdir.glob(f"fig{n}_*.png"))
        pdf = list(figdir.glob(f"fig{n}_*.pdf"))
        assert len(png) == 1 and len(pdf) == 1, n
        assert png[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert pdf[0].read_bytes()[:5] == b"%PDF-"
        assert png[0].stat().st_size > 10_000


def _campaign_file(tmp_path, sweep):
    text = MINI.read_text().split("[sweep]")[0] + "[sweep]\n" + sweep + "\n" + \
        "[set]" + MINI.read_text().split("[set]")[1]
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("sweep, key, value", [
    ('"grains.size.sigmaphi" = [0.1, 0.2]', "grains.size.sigmaphi", 0.1),
    ('"flow.shields" = [0.02, -0.01]', "flow.shields", -0.01),
    ('"flow.shieldz" = [0.02]', "flow.shieldz", 0.02),
    ('"flow.grid_spacing" = ["0.2 mm", "2 kg"]', "flow.grid_spacing", "2 kg"),
    ('"flow.shields" = 0.02', "flow.shields", 0.02),
])
def test_bad_sweep_is_one_scene_error_naming_the_key(tmp_path, sweep, key, value):
    path = _campaign_file(tmp_path, sweep)
    with pytest.raises(SceneError) as err:
        load_campaign(path)
    assert err.value.path == key and err.value.value == value
    out = tmp_path / "never"
    r = subprocess.run([sys.executable, "-m", "saltation", "campaign", "run", str(path), "-o", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"saltation: error: {key} = "), r.stderr
    assert not out.exists()


def test_unknown_campaign_name():
    with pytest.raises(SceneError, match="paper"):
        load_campaign("no-such-campaign")


def test_failed_member_is_reported_and_does_not_stop_the_others(cache, tmp_path):
    # a speed limit no grain can keep stops one member at its first steps; the other runs on
    path = _campaign_file(tmp_path, '"grains.size.sigma_phi" = [0.5]\n"run.max_speed" = ["50 m/s", "1 um/s"]')
    folder = tmp_path / "fail"
    r = subprocess.run([sys.executable, "-m", "saltation", "campaign", "run", str(path), "-o", str(folder),
                        "--workers", "2"], capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    failed = [line for line in r.stderr.splitlines() if line.startswith("saltation: member")]
    assert len(failed) == 1 and "max_speed=1 um/s" in failed[0] and "SimulationError" in failed[0], r.stderr
    assert "1 run, 0 already complete, 1 failed" in r.stdout
    with xr.open_dataset(folder / "summary.nc") as ds:
        assert ds["run_complete"].dims == ("sigma_phi", "max_speed")
        assert ds["run_complete"].values.tolist() == [[1, 0]]
        assert np.isfinite(ds["total_flux"].values[0, 0]).all() and np.isnan(ds["total_flux"].values[0, 1]).all()
    assert [r["event"] for r in Log(folder).read() if r["event"] in ("run", "failed")].count("failed") == 1


def test_executor_section(tmp_path):
    text = MINI.read_text()
    p = tmp_path / "ex.toml"
    p.write_text(text + '\n[executor]\nkind = "dask"\naddress = "tcp://127.0.0.1:8786"\nworkers = 3\n')
    assert load_campaign(p, check=False).executor == {"kind": "dask", "address": "tcp://127.0.0.1:8786", "workers": 3}
    p.write_text(text + '\n[executor]\nkind = "slurm"\n')
    with pytest.raises(SceneError) as err:
        load_campaign(p, check=False)
    assert err.value.path == "executor.kind"
    p.write_text(text + '\n[executors]\nkind = "dask"\n')
    with pytest.raises(SceneError) as err:
        load_campaign(p, check=False)
    assert err.value.path == "executors"


def test_seeds_are_a_dimension(cache, tmp_path):
    text = MINI.read_text().replace('[sweep]\n"grains.size.sigma_phi" = [0.2, 0.5]\n"flow.shields" = [0.03, 0.06]',
                                    '[sweep]\n"grains.size.sigma_phi" = [0.5]\n"flow.shields" = [0.06]')
    text = text.replace('description = ', 'seeds = [1, 2]\ndescription = ')
    path = tmp_path / "seeds.toml"
    path.write_text(text)
    study = load_campaign(path)
    assert [d.name for d in study.dims] == ["sigma_phi", "shields", "seed"]
    assert [m.scene.si["grains.seed"] for m in study.members] == [1, 2]
    assert len({m.sample for m in study.members}) == 2  # another seed is another sample
    report = run_campaign(study, tmp_path / "out", workers=2)
    assert len(report["done"]) == 2 and len(report["beds"]) == 2
    with xr.open_dataset(tmp_path / "out" / "summary.nc") as ds:
        assert ds["total_flux"].dims == ("sigma_phi", "shields", "seed", "window")
        assert list(ds["seed"].values) == [1, 2]
        x = ds["bed_x"].sel(sigma_phi=0.5, shields=0.06)
        assert not np.array_equal(x.sel(seed=1).values, x.sel(seed=2).values)
    from saltation.campaign import make_figures

    written = make_figures(tmp_path / "out", tmp_path / "figs", formats=["png"], figures=[4, 6])
    assert [p.name for p in written] == ["fig4_flux_vs_shields.png", "fig6_d50_vs_sigma.png"]


def test_findings_of_the_paper_are_measured_on_the_summary(proc_dir):
    """Each of the paper's five findings becomes a number and an agree/disagree verdict from summary.nc alone;
    the first one's spread over sigma_phi is recomputed here from the summary independently."""
    import xarray as xr

    from saltation.campaign.findings import findings_table, measure

    folder, _ = proc_dir
    rows = measure(folder)
    assert len(rows) == 5
    assert all(isinstance(r["agree"], bool) and r["measured"] and r["why"] for r in rows)
    with xr.open_dataset(folder / "summary.nc") as ds:
        q = ds["total_flux"].sel(window="steady").transpose("sigma_phi", "shields").values
    on = q > 1e-3 * np.nanmax(q)
    cols = [j for j in range(q.shape[1]) if on[:, j].sum() >= 2]
    if cols:
        cv = np.mean([q[on[:, j], j].std() / q[on[:, j], j].mean() for j in cols])
        assert f"Q varies over sigma_phi by {cv:.0%}" in rows[0]["measured"]
    table = findings_table(folder)
    assert table.count("\n") == 6 and "at Theta = 0.01 only sigma_phi = 0.5 transports" in table


def test_interrupt_stops_the_running_members():
    """On an interrupt (close with cancel) the pool's workers are stopped, not left computing: the members
    they ran resume from their checkpoints on the next run."""
    import time

    ex = ProcessExecutor(workers=2)
    futures = [ex.submit(time.sleep, 60) for _ in range(2)]
    deadline = time.time() + 60
    while not all(f.running() for f in futures) and time.time() < deadline:
        time.sleep(0.05)
    procs = list(ex._pool._processes.values())
    assert len(procs) == 2 and all(p.is_alive() for p in procs)
    t0 = time.time()
    ex.close(cancel=True)
    assert not any(p.is_alive() for p in procs)
    assert time.time() - t0 < 10  # far sooner than the 60 s the members would have taken
