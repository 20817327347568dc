"""Campaigns: a miniature 2 x 2 study run on local processes and on a Dask LocalCluster, re-runs that skip
finished members and resume interrupted ones, the summary, the figures and the errors."""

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

MINI = Path(__file__).parent / "data" / "mini_campaign.toml"
WALL = ("wall_time_run", "wall_time_initial_flow", "wall_time_checkpoints")
#: Deadlines [s] for the commands run in a subprocess: one refused at once, one that computes (a bed, runs).
QUICK, LONG = 120, 900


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


def test_shipped_paper_campaigns_have_seeds(tmp_path, capsys):
    """paper: the 42 members with seeds 1, 2, 3 (126 runs, one bed per sigma_phi and seed), seed 1 being the runs of
    the single-seed campaign; paper-onset: seeds 4 ... 8 of the onset cells, with paper's settings."""
    from saltation.campaign.ensemble import _settings
    from saltation.cli import main

    paper = load_campaign("paper")
    assert [(d.name, d.key, list(d.values)) for d in paper.dims][2] == ("seed", "grains.seed", [1, 2, 3])
    assert [len(d.values) for d in paper.dims] == [6, 7, 3] and len(paper.members) == 126
    assert len({m.sample for m in paper.members}) == 18
    assert all(m.scene.si["grains.seed"] == m.params["seed"] for m in paper.members)
    # without seeds = [...] the campaign is the single-seed one: its members are the seed-1 members, file for file
    text = (Path(__file__).parents[1] / "src/saltation/campaigns/paper.toml").read_text()
    assert "seeds = [1, 2, 3]\n" in text
    single = tmp_path / "single.toml"
    single.write_text(text.replace("seeds = [1, 2, 3]\n", ""))
    one = load_campaign(single)
    assert len(one.members) == 42
    assert [m.digest for m in one.members] == [m.digest for m in paper.members if m.params["seed"] == 1]
    onset = load_campaign("paper-onset")
    assert [(d.name, list(d.values)) for d in onset.dims] == [
        ("sigma_phi", [0.0, 0.1, 0.2]), ("shields", [0.01, 0.02, 0.03, 0.04, 0.05]), ("seed", [4, 5, 6, 7, 8])]
    assert len(onset.members) == 75
    # the same scenes as paper's members but for the seed: a summary of each can be combined along seed
    assert _settings(xr.Dataset(attrs={"campaign_toml": onset.text})) == \
        _settings(xr.Dataset(attrs={"campaign_toml": paper.text}))
    assert not {m.digest for m in onset.members} & {m.digest for m in paper.members}
    assert main(["campaign", "show", "paper"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == ("campaign paper: 126 members over sigma_phi (grains.size.sigma_phi, 6) x shields (flow.shields, "
                      "7) x seed (grains.seed, 3); base scene paper (embedded)")
    assert out[1:5] == ["  sigma_phi: 0.0, 0.1, 0.2, 0.3, 0.4, 0.5", "  shields: 0.01, 0.02, 0.03, 0.04, 0.05, 0.06, 0.07",
                        "  seed: 1, 2, 3", "  18 bed samples"]
    assert len(out) == 5 + 126 and out[5].split()[:3] == ["sigma_phi=0.0", "shields=0.01", "seed=1"]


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


def test_rerun_does_no_work_and_redoes_a_deleted_member(proc_dir, proc_reference, mini, capsys):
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
                       capture_output=True, text=True, timeout=QUICK)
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
                        "--workers", "2"], capture_output=True, text=True, timeout=LONG)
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


# A synthetic summary.nc for the findings, with the summary's variables and dimensions (checked against a
# real one below) and values chosen so that every measured number is known in advance.
SIGMAS = [0.0, 0.1, 0.3, 0.5]
THETAS = [0.01, 0.02, 0.04, 0.08]
Q_OF_THETA = [1e-5, 3e-5, 8e-5]  # steady Q at Theta = 0.02, 0.04, 0.08 (times a factor per sigma_phi)
ZB = 0.00525  # bed surface, 0.25 mm above the 5 mm node: nodes at -0.25, 0.75 ... mm above it (none at 0, 2, 6 cm)
Z = np.arange(101) * 1e-3
D50B = 250e-6
RHO_P, RHO_F, G = 2700.0, 1.225, 9.81  # the paper scene's
SCALE = D50B * np.sqrt((RHO_P / RHO_F - 1) * G * D50B)  # Q* = Q / SCALE; 5.81e-4 m^2/s
MEMBER = ("sigma_phi", "shields")
FINDINGS_USE = {"total_flux": MEMBER + ("window",), "d50_transport": MEMBER + ("window",),
                "scaled_flux": MEMBER + ("window",), "mass_flux": MEMBER + ("window",),
                "d50_bed": MEMBER, "bed_surface_z": MEMBER, "run_complete": MEMBER,
                "flux_profile": MEMBER + ("window", "z"), "d50_transport_profile": MEMBER + ("window", "z")}


def _synthetic_dataset(factor=(0.9, 1.0, 1.1, 1.0), at_001=(0.0, 0.0, 0.0, 2e-6), off=(),
                       ratio=(1.0, 0.96, 0.88, 0.80), over_theta=(0.95, 1.0, 1.05), d50_at=(300, 250, 230),
                       low_share=(0.60, 0.62, 0.64, 0.66), efold_mm=(8.0, 7.0, 6.0, 5.0)):
    """One seed's summary (no seed dimension). Steady window:

    - Q(sigma_i, Theta_j) = Q_OF_THETA[j] * factor[i] for Theta >= 0.02, at_001[i] at Theta = 0.01, 0 at the
      (sigma_phi, Theta) in ``off``; Q* = Q / SCALE (so Q > 5.8e-8 m^2/s transports), rho_p Q = RHO_P Q;
    - d50,t = D50B * ratio[i] * over_theta[j] for Theta >= 0.02 (NaN without transport), d50,b = D50B;
    - d50,t(z) = d50_at (um) at the nodes 0, 1 and 3 cm above the bed surface (flat around each of them);
    - q(z): a tent between the first and the last node below 2 cm above the bed holding low_share[i] of Q
      (zero at the nodes around h = 0 and h = 2 cm, so that the integral from exactly there to exactly there, linear
      between nodes, is low_share Q), then Q (1 - low_share) / L exp(-(h - 2 cm) / L), L = efold_mm, from the
      first node above 2.1 cm on (a pure exponential: the fit over 2-6 cm returns L).

    The transient window holds other values (no sorting by size, the same Q everywhere), so that a finding
    measured on it would come out differently.
    """
    ns, nt, nz = len(SIGMAS), len(THETAS), len(Z)
    h = Z - ZB
    q = np.zeros((ns, nt))
    q[:, 0] = at_001
    q[:, 1:] = np.outer(factor, Q_OF_THETA)
    for s, t in off:
        q[SIGMAS.index(s), THETAS.index(t)] = 0.0
    d50t = D50B * np.outer(ratio, [np.nan, *over_theta])
    d50t[:, 0] = D50B * np.asarray(ratio)
    d50t[q == 0] = np.nan
    d50z = 1e-6 * np.interp(h, [-0.001, 0.0005, 0.009, 0.0105, 0.029, 0.0305],
                            np.repeat(np.asarray(d50_at, float), 2))
    low = (h > 0) & (h < 0.02)
    k = np.flatnonzero(low)  # 19 nodes, h = 0.75 ... 19.75 mm
    tent = np.interp(h, [h[k[0]], h[k[9]], h[k[-1]]], [0.0, 1.0, 0.0]) * low
    tent /= 0.5 * (h[k[-1]] - h[k[0]])  # unit area
    profile = np.zeros((ns, nt, nz))
    for i in range(ns):
        L = efold_mm[i] * 1e-3
        shape = low_share[i] * tent + np.where(h >= 0.021, (1 - low_share[i]) / L * np.exp(-(h - 0.02) / L), 0.0)
        profile[i] = q[i][:, None] * shape[None, :]
    Q = np.stack([np.full((ns, nt), 1e-5), q], axis=-1)
    D = np.stack([np.full((ns, nt), D50B), d50t], axis=-1)
    P = np.stack([np.full((ns, nt, nz), 1e-3), profile], axis=2)
    DZ = np.stack([np.full((ns, nt, nz), D50B), np.broadcast_to(d50z, (ns, nt, nz))], axis=2)
    dims = FINDINGS_USE
    return xr.Dataset({"total_flux": (dims["total_flux"], Q), "d50_transport": (dims["d50_transport"], D),
                       "scaled_flux": (dims["scaled_flux"], Q / SCALE), "mass_flux": (dims["mass_flux"], RHO_P * Q),
                       "d50_bed": (dims["d50_bed"], np.full((ns, nt), D50B)),
                       "bed_surface_z": (dims["bed_surface_z"], np.full((ns, nt), ZB)),
                       "run_complete": (dims["run_complete"], np.ones((ns, nt), np.int8)),
                       "flux_profile": (dims["flux_profile"], P),
                       "d50_transport_profile": (dims["d50_transport_profile"], DZ)},
                      coords={"sigma_phi": SIGMAS, "shields": THETAS, "z": Z,
                              "window": np.array(["transient", "steady"], dtype=object)})


def _write(ds, folder):
    folder.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(folder / "summary.nc", engine="netcdf4", encoding={"window": {"dtype": str}})
    return folder


def _synthetic_summary(folder, **change):
    """Write one seed's ``folder/summary.nc`` (:func:`_synthetic_dataset`)."""
    return _write(_synthetic_dataset(**change), folder)


def _ensemble_summary(folder, per_seed, seeds=None, campaign="synthetic"):
    """Write ``folder/summary.nc`` with a dimension seed: one :func:`_synthetic_dataset` per dict of ``per_seed``."""
    seeds = seeds or list(range(1, len(per_seed) + 1))
    ds = xr.concat([_synthetic_dataset(**kw) for kw in per_seed], dim="seed").assign_coords(seed=seeds)
    ds = ds.transpose("sigma_phi", "shields", "seed", ...)
    ds.attrs["campaign"] = campaign
    return _write(ds, folder)


NAMES = ["total Q depends on Theta", "d50,t falls as sigma_phi grows", "d50,t falls with height",
         "q(z) is alike for all sigma_phi", "at Theta = 0.01 only sigma_phi = 0.5"]


def test_findings_all_hold_on_a_summary_made_to_agree(tmp_path):
    from saltation.campaign.findings import findings_table, measure

    rows = measure(_synthetic_summary(tmp_path / "agree"))
    assert [r["finding"][: len(n)] for r, n in zip(rows, NAMES)] == NAMES and len(rows) == 5
    assert [r["agree"] for r in rows] == [True] * 5
    assert all(isinstance(r["agree"], bool) and r["why"] for r in rows)
    # 1. Q = A(Theta) (0.9, 1, 1.1, 1): coefficient of variation sqrt(0.005) = 7.1 % at every Theta; 8e-5 / 1e-5
    one = rows[0]["measured"]
    assert "Q varies over sigma_phi by 7% " in one and "Theta = 0.02...0.08" in one and "grows 8.0x" in one
    assert "no transport" not in one
    # 2. d50,t / d50,b = ratio by sigma_phi; over Theta (0.95, 1, 1.05): spread sqrt(0.05 / 30) = 4.1 %
    assert rows[1]["measured"] == ("d50,t/d50,b = 0.96 at sigma_phi = 0.1 and 0.80 at 0.5 (mean over Theta >= 0.02 "
                                   "where there is transport; by sigma_phi: 1.00, 0.96, 0.88, 0.80); at sigma_phi = 0.5 "
                                   "d50,t varies by 4% over Theta")
    # 3. 300, 250, 230 um at 0, 1, 3 cm: 50 um over the first cm, 20 um over the next two
    assert rows[2]["measured"] == ("sigma_phi = 0.5, Theta = 0.04: d50,t = 300 um at the bed surface, 250 um 1 cm "
                                   "above, 230 um 3 cm above (50 um over the first cm, 10 um/cm above)")
    # 4. the shares and decay heights built in
    four = rows[3]["measured"]
    assert four == ("Theta = 0.04: share of Q in the lowest 2 cm 0.60, 0.62, 0.64, 0.66; e-folding height over "
                    "2-6 cm 8.0, 7.0, 6.0, 5.0 mm (sigma_phi = 0, 0.1, 0.3, 0.5)")
    # 5. only sigma_phi = 0.5 moves at Theta = 0.01 (Q* = 2e-6 / 5.81e-4 = 3.4e-3 > 1e-4)
    assert rows[4]["measured"] == ("steady Q at Theta = 0.01: 0.00e+00, 0.00e+00, 0.00e+00, 2.00e-06 m^2/s "
                                   "(sigma_phi = 0, 0.1, 0.3, 0.5); transporting (Q* > 1e-4): sigma_phi = 0.5")
    # every verdict names the statistic that decided it, with its value
    assert rows[0]["statistic"] == "coefficient of variation over sigma_phi 7%; growth 8.0x"
    assert rows[1]["statistic"] == "steps within 0.02: yes; spread over Theta 4%"
    assert rows[2]["statistic"] == "excess of the near-bed drop 30 um"  # 50 - |250 - 230|
    assert rows[3]["statistic"] == "range of the shares 0.06; decay height falls: yes"
    assert rows[4]["statistic"] == "onset fractions 0/1, 0/1, 0/1, 1/1"
    table = findings_table(tmp_path / "agree" / "summary.nc")
    lines = table.splitlines()
    assert len(lines) == 7 and lines[0] == "| finding of the paper | this campaign | decided by | agree? |"
    assert all("| agree (" in line for line in lines[2:])
    assert lines[2].count(" | ") == 3 and "| coefficient of variation over sigma_phi 7%; growth 8.0x |" in lines[2]


@pytest.mark.parametrize("change, fails, measured", [
    # Q spreads over sigma_phi by sqrt(0.125) = 35 %
    ({"factor": (0.5, 1.0, 1.5, 1.0)}, 0, ["Q varies over sigma_phi by 35% ", "grows 8.0x"]),
    # sigma_phi = 0 does not move at Theta = 0.02
    ({"off": [(0.0, 0.02)]}, 0, ["; no transport for sigma_phi = 0 up to Theta = 0.02"]),
    # d50,t / d50,b rises from sigma_phi = 0.1 to 0.3
    ({"ratio": (1.0, 0.85, 0.90, 0.80)}, 1, ["by sigma_phi: 1.00, 0.85, 0.90, 0.80)", "varies by 4% over"]),
    # d50,t varies over Theta by sqrt(0.06) = 24 %
    ({"over_theta": (0.7, 1.0, 1.3)}, 1, ["0.80 at 0.5", "d50,t varies by 24% over Theta"]),
    # d50,t(z) falls slowly over the first cm, fast above it
    ({"d50_at": (300, 290, 230)}, 2, ["300 um at the bed surface, 290 um 1 cm above, 230 um 3 cm above "
                                      "(10 um over the first cm, 30 um/cm above)"]),
    # q(z) differs between sigma_phi in the lowest 2 cm
    ({"low_share": (0.50, 0.55, 0.60, 0.80)}, 3, ["lowest 2 cm 0.50, 0.55, 0.60, 0.80;", "8.0, 7.0, 6.0, 5.0 mm"]),
    # q(z) decays more slowly above for larger sigma_phi
    ({"efold_mm": (5.0, 6.0, 7.0, 8.0)}, 3, ["0.60, 0.62, 0.64, 0.66;", "2-6 cm 5.0, 6.0, 7.0, 8.0 mm"]),
    # d50,t / d50,b rises from sigma_phi = 0 to 0.1 (the first step counts too)
    ({"ratio": (0.90, 0.96, 0.88, 0.80)}, 1, ["by sigma_phi: 0.90, 0.96, 0.88, 0.80)"]),
    # nothing moves at Theta = 0.01
    ({"at_001": (0.0, 0.0, 0.0, 0.0)}, 4, ["transporting (Q* > 1e-4): sigma_phi = none"]),
    # sigma_phi = 0.5 just below the transport threshold: Q* = 0.9e-4
    ({"at_001": (0.0, 0.0, 0.0, 0.9e-4 * SCALE)}, 4, ["transporting (Q* > 1e-4): sigma_phi = none"]),
    # sigma_phi = 0.3 moves at Theta = 0.01 too
    ({"at_001": (0.0, 0.0, 1e-6, 2e-6)}, 4, ["0.00e+00, 0.00e+00, 1.00e-06, 2.00e-06 m^2/s",
                                              "transporting (Q* > 1e-4): sigma_phi = 0.3, 0.5"]),
])
def test_a_finding_that_fails_is_measured_and_disagrees(tmp_path, change, fails, measured):
    from saltation.campaign.findings import findings_table, measure

    rows = measure(_synthetic_summary(tmp_path / "one-fails", **change))
    assert [r["agree"] for r in rows] == [i != fails for i in range(5)]
    for fragment in measured:
        assert fragment in rows[fails]["measured"], rows[fails]["measured"]
    lines = findings_table(tmp_path / "one-fails").splitlines()[2:]
    assert [("| disagree (" in line) for line in lines] == [i == fails for i in range(5)]


@pytest.mark.parametrize("qstar, moves", [(0.9e-4, False), (1.1e-4, True)])
def test_one_definition_of_transport_decides_the_onset(tmp_path, qstar, moves):
    """A member transports when its steady Q* exceeds 1e-4: sigma_phi = 0.5 at Theta = 0.01 just below or just above
    it is counted as still or moving by the onset fraction, the finding and the tables alike."""
    from saltation.campaign.ensemble import TRANSPORT_THRESHOLD, ensemble_tables, onset, open_summaries
    from saltation.campaign.findings import measure

    assert TRANSPORT_THRESHOLD == 1e-4
    folder = _synthetic_summary(tmp_path / "edge", at_001=(0.0, 0.0, 0.0, qstar * SCALE))
    ds = open_summaries(folder)
    assert float(onset(ds)["onset_fraction"].sel(sigma_phi=0.5, shields=0.01)) == (1.0 if moves else 0.0)
    assert int(ds["transports"].sel(sigma_phi=0.5, shields=0.01)) == moves
    rows = measure(folder)
    assert [r["agree"] for r in rows] == [True, True, True, True, moves]
    assert rows[4]["statistic"] == f"onset fractions 0/1, 0/1, 0/1, {int(moves)}/1"
    assert ("| 0.5 | 1/1 | 1/1 | 1/1 | 1/1 |" if moves else "| 0.5 | 0/1 | 1/1 | 1/1 | 1/1 |") in ensemble_tables(ds)


def test_layer_integral_runs_from_exactly_the_bed_surface_to_exactly_2_cm():
    """The share of Q in the lowest 2 cm integrates q(z), linear between nodes, from the bed surface itself to 2 cm
    above it: with nodes at -0.5, 0.5 ... mm and q = h, the integral is 0.02^2 / 2 = 2e-4 m^2 (the nodes inside
    alone, 0.5 ... 19.5 mm, would give (19.5^2 - 0.5^2) / 2 mm^2 = 1.9e-4)."""
    from saltation.campaign.findings import layer_integral

    h = (np.arange(-1, 60) + 0.5) * 1e-3
    assert layer_integral(h, h, 0.0, 0.02) == pytest.approx(2e-4, rel=1e-12)
    inside = (h > 0) & (h < 0.02)
    assert np.trapezoid(h[inside], h[inside]) == pytest.approx(1.9e-4, rel=1e-12)  # what the nodes alone hold
    assert layer_integral(h, np.full(h.shape, 3.0), 0.0, 0.02) == pytest.approx(0.06, rel=1e-12)
    # a bed surface between nodes: from 0.25 mm to 20.25 mm of q = h: (20.25^2 - 0.25^2) / 2 mm^2
    assert layer_integral(h, h, 0.25e-3, 0.02025) == pytest.approx(205.0e-6, rel=1e-12)


def test_findings_on_the_campaign_summary(proc_dir):
    """The synthetic summaries above have the real one's layout; on the real one every finding is measured,
    and the Theta = 0.01 one (the nearest Theta of the mini campaign: 0.03) quotes its steady Q as written."""
    from saltation.campaign.findings import measure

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


def test_interrupt_stops_the_running_members(tmp_path):
    """On an interrupt (close with cancel) the pool's workers are stopped, not left computing: the members
    they ran resume from their checkpoints on the next run."""
    from concurrent.futures.process import BrokenProcessPool

    from campaign_helpers import join_within, mark_and_sleep, wait_until

    sleep = 60.0
    tasks = [{"started": str(tmp_path / f"started-{i}"), "finished": str(tmp_path / f"finished-{i}"),
              "seconds": sleep} for i in range(2)]
    with ProcessExecutor(workers=2) as ex:
        futures = [ex.submit(mark_and_sleep, task) for task in tasks]
        started = [Path(t["started"]) for t in tasks]
        # running() only says a call was queued to a worker: wait until both workers execute the members
        assert wait_until(lambda: all(p.exists() for p in started), timeout=120), "the members never started"
        procs = list(ex._pool._processes.values())
        pids = sorted(int(p.read_text()) for p in started)
        assert len(procs) == 2 and pids == sorted(p.pid for p in procs)  # one member in each worker
        t0 = time.monotonic()
        ex.close(cancel=True)
        closed_after = time.monotonic() - t0
    exitcodes = [join_within(p, timeout=30) for p in procs]
    stopped_after = time.monotonic() - t0
    assert all(code is not None and code < 0 for code in exitcodes), exitcodes  # killed by a signal
    assert not any(p.is_alive() for p in procs)
    assert stopped_after < sleep / 4, (closed_after, stopped_after)  # far sooner than the members would end
    for f in futures:
        assert isinstance(f.exception(timeout=30), BrokenProcessPool)  # the members did not finish
    assert not any(Path(t["finished"]).exists() for t in tasks)
