"""A short coupled run end to end: bed preparation, initial flow, the netCDF output contract, the CLI."""

import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from scipy.optimize import brentq

from saltation import load_scene
from saltation import build_simulation
from saltation.kernels import loops
from saltation.application import bed as bedmod
from saltation.io.netcdf import VARIABLES, write_dataset

#: a small but complete scene: 120 mobile + 20 fixed grains over 5 mm, strong wind, 20 ms
SMALL = ["grains.count=120", "bed.fixed_count=20", "domain.length=5 mm", "bed.placement_height=12 mm",
         "flow.shields=0.06", "run.duration=20 ms", "run.progress=false", "output.snapshot_interval=5 ms",
         "output.profile_interval=2 ms", "output.windows.steady=[\"10 ms\", \"end\"]",
         "bed.min_settle_time=0.05 s", "bed.max_settle_time=2 s"]

REQUIRED = ["wind_speed", "volume_fraction", "flux", "grain_diameter", "grain_fixed", "grain_flux", "total_flux",
            "flux_profile", "d50_transport", "d50_transport_profile", "d50_bed", "grain_x", "grain_z", "grain_vx",
            "grain_vz", "grain_omega", "snapshot_time"]


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    cache = tmp_path_factory.mktemp("beds")
    orig = bedmod.cache_paths
    bedmod.cache_paths = lambda key: (cache / "pkg" / f"{key}.nc", cache / f"{key}.nc")
    try:
        scene = load_scene(overrides=SMALL)
        sim = build_simulation(scene)
        ds = sim.run()
        path = write_dataset(ds, tmp_path_factory.mktemp("out") / "run.nc")
        yield scene, sim, ds, path, cache
    finally:
        bedmod.cache_paths = orig


def test_output_contract(small_run):
    scene, sim, ds, path, _ = small_run
    with xr.open_dataset(path) as back:
        for name in REQUIRED + ["time", "z", "grain", "window"]:
            assert name in back.variables, name
            assert back[name].attrs["units"] == VARIABLES[name][0]
            assert back[name].attrs["long_name"]
        assert back["wind_speed"].dims == ("time", "z")
        assert back["grain_flux"].dims == ("window", "grain")
        assert back["grain_x"].dims == ("snapshot", "grain")
        assert list(back["window"].values) == ["transient", "steady"]
        assert load_scene(text=back.attrs["scene"]).tree == scene.tree
        assert back.attrs["seed"] == 1
        assert back.attrs["time_step"] == pytest.approx(sim.dt)
        assert back.attrs["saltation_version"]


def test_flux_observables_are_consistent(small_run):
    """Eq. 14 against quantities computed here from what the run records, in a run with saltation.

    ``total_flux`` and ``grain_flux`` average ``output.sample_interval`` -step samples of the compiled
    accumulators over the window. The run below (the small scene's bed, 0.2 s: grains hop above 1 cm)
    takes a grain snapshot at every sample, so Q_i = mean over the window's samples of
    V_i u_x,i / (d_i Lx) is recomputed from the snapshots exactly (same instants, same numbers, only
    the order of the sums differs: round-off). The profile records of ``flux``, every 0.25 ms (82
    steps, not a multiple of the sample interval), are mostly other instants: their mean over the
    window estimates Q with the sampling error of N such instants, which the record itself sizes."""
    scene, sim, ds, _, _ = small_run
    # the profile integrates to the total (grains stay inside the grid)
    integral = ds["flux_profile"].sum("z") * sim.dz
    assert np.allclose(integral, ds["total_flux"], rtol=1e-9)
    # fixed grains carry no flux
    fixed = ds["grain_fixed"].values == 1
    assert np.all(ds["grain_flux"].values[:, fixed] == 0)
    d50 = float(ds["d50_transport"].sel(window="transient"))
    assert float(ds["grain_diameter"].min()) <= d50 <= float(ds["grain_diameter"].max())

    every = int(scene.si["output.sample_interval"])
    sample_dt = every * sim.dt  # the same bed (cached by the fixture), so the same time step
    run = load_scene(overrides=SMALL + ["run.duration=0.2 s", 'output.windows.steady=["0.1 s", "end"]',
                                        f"output.snapshot_interval={sample_dt!r} s", "output.profile_interval=0.25 ms"])
    rsim = build_simulation(run)
    assert rsim.dt == sim.dt
    out = rsim.run()
    lx = run.si["domain.length"]
    mobile = out["grain_fixed"].values == 0
    d = out["grain_diameter"].values
    t = out["snapshot_time"].values
    assert np.allclose(np.diff(t), sample_dt, rtol=1e-9)  # a snapshot at every sample
    # V_i / d_i = pi d_i^2 / 6: the Eq. 14 summand of every grain at every snapshot, fixed grains none
    q = np.where(mobile, np.pi / 6 * d**2 * out["grain_vx"].values / lx, 0.0)
    assert out["grain_z"].values[:, mobile].max() > 0.01  # saltation, not only creep at the bed
    rec_t, rec_q = out["time"].values, out["flux"].values
    # the recorded instantaneous flux, where a record and a snapshot fall on the same step (every 5th
    # record), is the same sum (round-off: 120 terms)
    at = np.flatnonzero(np.isclose(rec_t[:, None], t[None, :], rtol=0, atol=1e-3 * sim.dt).any(axis=1))
    assert at.size >= 100
    snap = np.argmin(np.abs(rec_t[at, None] - t[None, :]), axis=1)
    assert np.allclose(rec_q[at], q[snap].sum(axis=1), rtol=1e-12, atol=1e-12 * np.abs(q).sum(axis=1).max())
    for w in ("transient", "steady"):
        start = float(out["window_start"].sel(window=w))
        assert run.si[f"output.windows.{w}"][1] == math.inf  # both windows run to the end
        # samples: after each block of `every` steps (so not the t = 0 snapshot), start <= t
        sel = (np.arange(t.size) >= 1) & (t >= start)
        assert np.all(np.abs(t[1:] - start) > 1e-3 * sim.dt)  # no sample on the edge: the selection is unambiguous
        # (one sample is 1.5e-4 of a window; the sum of ~6600 weights carries round-off ~1e-12)
        assert sel.sum() * sample_dt == pytest.approx(float(out["window_length"].sel(window=w)), rel=1e-9, abs=0)
        qi = q[sel].mean(axis=0)
        total = float(out["total_flux"].sel(window=w))
        assert total > 0
        # round-off: each side sums ~6600 x 120 products in another order, eps * N ~ 1e-12 of the summands'
        # size; 1e-9 of the mean |summand| per grain (exactly 0 for fixed grains), of the total for the sum
        assert np.all(np.abs(out["grain_flux"].sel(window=w).values - qi) <= 1e-9 * np.abs(q[sel]).mean(axis=0))
        assert total == pytest.approx(qi.sum(), rel=1e-9, abs=0)
        # the time average of the record over the window: N instants of a fluctuating flux; as independent
        # draws their mean would miss the mean over all samples by sigma/sqrt(N) (a bit less: they are a
        # subset), and records 0.25 ms apart, well inside a hop (~10 ms), are correlated so the subset tracks
        # the full mean more closely still; a trend (the transient window) only inflates sigma. 4 sigma/sqrt(N)
        r = (rec_t > 0) & (rec_t >= start)
        n = int(r.sum())
        assert n >= 390
        sem = rec_q[r].std(ddof=1) / math.sqrt(n)
        assert abs(rec_q[r].mean() - total) <= 4 * sem
        if w == "steady":  # the transient window's trend (the flux grows from 0) makes its sigma ~ Q
            assert 4 * sem < 0.1 * total  # small enough to catch a wrong flux by 10 %


def mixing_length(u, dz, nu, u_star, kappa_wall, kappa, rc, r_vd):
    """Eq. 13 at z = dz/2, then the implicit march (A3) of docs/physics.md, written here (scipy's brentq per
    cell) to check saltation's flow with: l on the half nodes from the wind u on the full nodes. The bracket
    takes |u_j|, as the authors' code (itter_l) and flow.mixing_length.absolute_wind = true; at u_j = 0 there is
    no growth (the root of (A3))."""
    n = len(u) - 1
    l = np.zeros(n)
    z = 0.5 * dz
    l[0] = kappa_wall * z * -math.expm1(-z * u_star / (r_vd * nu))
    kdz = kappa * dz
    for j in range(1, n):
        lp, c = l[j - 1], abs(u[j]) / (2.0 * nu * rc)

        def g(L):
            return L - lp + kdz * math.expm1(-math.sqrt(c * (lp + L)))

        hi = lp + kdz  # g(lp) <= 0 <= g(hi)
        l[j] = lp if c == 0.0 else (hi if g(hi) <= 0.0 else brentq(g, lp, hi, xtol=1e-300, rtol=1e-15))
    return l


def test_run_is_physical(small_run):
    """The run stays finite, grains above z = 0; and the starting wind is the steady state of Sec. 2.3
    (Eq. 6 with the bed held fixed): where no grain is, F_d = 0, so the shear stress is the same on every
    half node up to the top, where it is rho_f u_*^2 (Eq. 7 evaluated here, with the mixing length
    marched here from that wind); and far above the bed it is a log layer, du/d ln(z - z_d) = u_*/kappa.

    kappa: the spin-up with the grains held marches the mixing length with ``kappa_transient`` (0.40;
    ``kappa`` = 0.41 only in the wall value Eq. 13 and the particle-free profile the spin-up starts from),
    so 0.40 is the slope of l(z), dl/dz = kappa [1 - exp(-sqrt(u l / (Rc nu)))] = kappa where
    u l >> Rc nu."""
    scene, sim, ds, _, _ = small_run
    u = ds["wind_speed"].values
    assert np.all(np.isfinite(u))
    assert np.all(u[:, 0] == 0)  # no-slip at z = 0
    phi = ds["volume_fraction"].values
    assert 0.3 < phi[0].max() < 0.95  # a packed bed
    assert float(ds["total_flux"].sel(window="transient")) > 0  # the wind moves grains forward
    G = sim.G
    assert np.all(G[loops.Z, : sim.nm] > 0)

    si = scene.si
    rho_f, nu = si["fluid.density"], si["fluid.viscosity"]
    # Eq. 16 for u_*, from the scene's Shields number
    u_star = math.sqrt(si["flow.shields"] * (si["grains.density"] - rho_f) * si["domain.gravity"]
                       * si["grains.size.d50"] / rho_f)
    assert ds.attrs["shear_velocity"] == pytest.approx(u_star, rel=1e-12)
    u0 = ds["initial_wind_speed"].values
    assert np.array_equal(u[0], u0)
    z = ds["z"].values
    dz = z[1] - z[0]
    zh = z[:-1] + 0.5 * dz
    mix = scene.laws["mixing_length"]
    kappa = mix.kappa_transient
    assert kappa == 0.40

    # log layer: 1/(du/dz) = (z - z_d) / A on the half nodes from 2 cm up (l > 8 mm, u l / (Rc nu) > 800:
    # the bracket of Eq. 8 is 1 to 1e-12). Corrections to a straight line: the viscous part of Eq. 7 adds
    # nu / (2 u_*^2) to 1/(du/dz), a constant that shifts z_d only, and nu^2 / (8 l u_*^3) ~ 1e-6 of it; a
    # stress off rho_f u_*^2 by e changes 1/(du/dz) by e/2: within the steady criterion (below) 1e-4.
    # rtol 1e-3 then holds with margin and tells kappa = 0.40 from 0.41 (2.5 %) apart.
    s = np.diff(u0) / dz
    up = zh > 0.02
    slope, intercept = np.polyfit(zh[up], 1.0 / s[up], 1)
    A, z_d = 1.0 / slope, -intercept / slope
    assert A == pytest.approx(u_star / kappa, rel=1e-3)
    assert 0 < z_d < 0.002  # the log layer's origin lies at the bed, far below the fitted heights

    # constant stress above the grains. The grains at t = 0 rest in the bed; slab j, [z_j - dz/2, z_j + dz/2],
    # holds none of them (F_d,j = 0) from the node j0 up, so tau is the same on the half nodes j0 - 1/2 and
    # above as at the top. The spin-up stops when u changes by < 1e-6 max u over 0.05 s: rho_f du/dt =
    # d tau/dz then bounds tau(z) - tau(Lz) by rho_f Lz 1e-6 max u / 0.05 s = 2e-4 rho_f u_*^2 here; 1e-3.
    top = float(np.max(ds["grain_z"].values[0] + 0.5 * ds["grain_diameter"].values))
    j0 = int(np.ceil((top + 0.5 * dz) / dz))
    l = mixing_length(u0, dz, nu, u_star, mix.kappa, kappa, mix.rc, mix.r_vd)
    tau = rho_f * (nu + l**2 * np.abs(s)) * s
    above = np.arange(j0 - 1, len(tau))
    assert zh[above[0]] > top
    worst = int(above[np.argmax(np.abs(tau[above] / (rho_f * u_star**2) - 1))])
    assert np.allclose(tau[above], rho_f * u_star**2, rtol=1e-3, atol=0), (
        f"initial wind: tau = {tau[worst] / (rho_f * u_star**2):.5f} rho_f u*^2 at z = {zh[worst] * 1e3:.2f} mm")


def test_bed_is_at_rest_cached_and_reused(small_run, monkeypatch):
    scene, sim, ds, _, cache = small_run
    key = bedmod.sample_key(scene)
    assert (cache / f"{key}.nc").exists()
    from saltation.io.bedfile import read_bed

    g = read_bed(cache / f"{key}.nc")
    assert g.mobile_count == 120 and g.count == 140
    # no overlap beyond a small fraction of a diameter in the settled bed
    x, z, d = g.x, g.z, g.d
    dx = x[:, None] - x[None, :]
    dx -= 0.005 * np.round(dx / 0.005)
    dist = np.hypot(dx, z[:, None] - z[None, :])
    np.fill_diagonal(dist, np.inf)
    overlap = 0.5 * (d[:, None] + d[None, :]) - dist
    assert overlap.max() < 0.01 * d.min()

    def no_settling(*a, **k):
        raise AssertionError("the cached bed should have been reused")

    monkeypatch.setattr(bedmod, "prepare_bed", no_settling)
    again = bedmod.bed_for_scene(scene)
    assert np.array_equal(again.x, g.x)
    # another Shields number is the same sample: same bed
    other = load_scene(overrides=SMALL + ["flow.shields=0.02"])
    assert bedmod.sample_key(other) == key
    # another seed is another sample
    assert bedmod.sample_key(load_scene(overrides=SMALL + ["grains.seed=2"])) != key


def test_cli_errors_exit_2_with_one_line():
    r = subprocess.run([sys.executable, "-m", "saltation", "run", "--set", "flow.shear_velocity=0.4 m"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        'saltation: error: flow.shear_velocity = "0.4 m": expected a velocity [length]/[time]']


def test_cli_scene_prints_the_resolved_scene():
    r = subprocess.run([sys.executable, "-m", "saltation", "scene", "--set", "flow.shields=0.05"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0
    s = load_scene(text=r.stdout)
    assert s.tree["flow"]["shields"] == 0.05
    assert s.tree["run"]["integrator"] == "position-verlet"


def test_eq14_for_grains_in_uniform_motion():
    """Grains coasting at constant velocity in vacuum: Q_i = V_i u_i / (d_i Lx) in every window, exactly."""
    from conftest import VACUUM, grains

    d = np.array([100e-6, 200e-6, 400e-6])
    u = np.array([0.5, -1.0, 2.0])
    g = grains([0.002, 0.010, 0.020], [0.01, 0.02, 0.03], d, vx=u)
    scene = load_scene(overrides=VACUUM + ["run.duration=2 ms", 'output.windows.steady=["1 ms", "end"]',
                                           'output.windows.middle=["0.5 ms", "1.5 ms"]'])
    sim = build_simulation(scene, grains=g, observers=[], prepare_flow=False)
    ds = sim.run()
    expect = np.pi / 6 * d**3 * u / (d * 0.025)
    for w in ("transient", "steady", "middle"):
        assert np.allclose(ds["grain_flux"].sel(window=w).values, expect, rtol=1e-9), w
        assert float(ds["flux_profile"].sel(window=w).sum() * sim.dz) == pytest.approx(expect.sum(), rel=1e-9)
    # Eq. 15: d50,t is the diameter where the cumulative flux (by size) reaches half the total
    assert float(ds["d50_transport"].sel(window="steady")) == pytest.approx(400e-6)


def test_initial_flow_is_steady_for_the_coupled_scheme_with_grains_held(small_run):
    """Sec. 2.3: the starting wind is the steady state of Eq. 6 over the bed held fixed. Running the
    coupled compiled step with every grain immobilised must leave it (and the stress profile) unchanged."""
    scene, *_ = small_run
    sim = build_simulation(scene, observers=[], progress=False)
    u0 = sim.u.copy()
    assert np.all(sim.beta == 0)
    sim.G[loops.INV_M] = 0.0
    sim.G[loops.INV_I] = 0.0
    sim.G[[loops.VX, loops.VZ, loops.OM]] = 0.0
    sim.advance(2000)
    assert np.max(np.abs(sim.u - u0)) < 1e-3 * u0.max()


def test_a_longer_run_is_the_shorter_one_continued_bit_for_bit(small_run):
    """run.duration and the output windows change what is recorded, not the trajectory: the same scene run twice
    as long, with its steady window later (as campaigns/ignition.toml's "long" variant does to the paper's runs),
    records over the first 20 ms the very flux, wind and grain snapshots of the 20 ms run. So a longer wait can
    only add what happens after the shorter run's end."""
    scene, _, ds, _, _ = small_run
    longer = load_scene(overrides=SMALL + ["run.duration=40 ms", 'output.windows.steady=["30 ms", "end"]'])
    assert longer.digest() != scene.digest()
    out = build_simulation(longer).run()
    n = ds.sizes["time"]
    assert out.sizes["time"] > n
    assert np.array_equal(out["time"].values[:n], ds["time"].values)
    for name in ("flux", "wind_speed"):
        assert np.array_equal(out[name].values[:n], ds[name].values), name
    k = ds.sizes["snapshot"]
    for name in ("grain_x", "grain_z", "grain_vx"):
        assert np.array_equal(out[name].values[:k], ds[name].values), name


def test_the_cell_grid_bound_at_load_holds_the_engines_grid(small_run):
    """The scene check's estimate of the neighbour grid (scene/loader.py: neighbour_cells) is an upper bound of the
    grid the engine builds (kernels/neighbours.py: _cell_grid) on this run's grains: cells no larger, no fewer
    columns or rows."""
    from saltation.kernels.neighbours import _cell_grid
    from saltation.scene.loader import neighbour_cells

    scene, sim, _, _, _ = small_run
    columns, rows, cut, _ = neighbour_cells(scene.si, scene.laws["size"].median_diameter())
    dmax, real_cut, ncx, _, _, ncz = _cell_grid.py_func(sim.G, sim.n, scene.si["domain.length"], scene.si["run.skin"], 3)
    assert dmax > scene.si["bed.fixed_diameter"]  # a polydisperse sample: the real cells are larger
    assert cut <= real_cut and 1 <= ncx <= columns and 1 <= ncz <= rows
