"""The initial flow of Sec. 2.3.

The steady start (the paper's) is the steady state of the discrete flow equations with the grains
at rest: every node's momentum residual below 1e-6 rho_f u*^2/dz and the drag of the bed equal to
rho_f u*^2 within 1e-4, checked by a residual written here from the equations of docs/physics.md and
against an independent steady solve (scipy's MINPACK root finder on those equations, not the
package's pseudo-time march). The published start (the authors' code) is 300 steps of the DEM time
step over the bed surface where Phi first drops to 0.4, whatever the flow update interval.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq, root

from saltation import build_simulation, load_scene
from saltation.kernels.layout import D, Z

RHO, NU, RHO_P, G = 1.225, 1.4e-5, 2700.0, 9.81
KAPPA, KAPPA_T, RC, RVD = 0.41, 0.40, 7.0, 26.0  # Table 1 / the published code (docs/physics.md)
SMALL = ["grains.count=300", "bed.fixed_count=20", "domain.length=5 mm", "domain.height=2 cm",
         "bed.placement_height=2 cm", "bed.min_settle_time=0.05 s", "run.progress=false", "run.duration=1 ms"]


@pytest.fixture(scope="module")
def bed():
    """A settled bed of 300 mobile grains (sigma_phi = 0.5) under 2 cm of flow grid (100 nodes)."""
    sim = build_simulation(load_scene(overrides=SMALL), observers=[], prepare_flow=False)
    return sim.grains()


def _slab(r, a, b):
    """Eq. 12: the volume of a sphere of radius r between heights a < b from its centre."""
    a, b = np.clip(a, -r, r), np.clip(b, -r, r)
    f = lambda s: math.pi * (r * r * s - s**3 / 3.0)  # noqa: E731  (pi (d^2/4 s - s^3/3))
    return f(b) - f(a)


class Equations:
    """The discrete steady Eq. 6-13 over resting grains, written from docs/physics.md (no package code)."""

    def __init__(self, z, d, lx, dz, n, u_star, phi_max=0.95, absolute=True, still=0.0):
        self.z, self.d, self.lx, self.dz, self.n, self.u_star = z, d, lx, dz, n, u_star
        self.absolute = absolute  # Eq. 8 with |u_j| (the authors' code), else l held where u_j <= 0
        self.still = still  # l also held where |u_j| < still [m/s] (the fallback start)
        # slab weights W[j, i] = V_ij / (Lx d_i dz); everything below the grid in slab 0, above it in slab n
        self.W = np.zeros((n + 1, z.size))
        for i, (zi, di) in enumerate(zip(z, d)):
            r = di / 2
            for j in range(n + 1):
                lo = (j - 0.5) * dz - zi if j > 0 else -r
                hi = (j + 0.5) * dz - zi if j < n else r
                if hi > -r and lo < r:
                    self.W[j, i] = _slab(r, lo, hi) / (lx * di * dz)
        self.phi = np.minimum(self.W.sum(axis=1), phi_max)
        self.vol = math.pi / 6 * d**3

    def drag(self, u):
        """Eq. 3-5 on each resting grain (the wind linear between nodes, none at or below z = 0), then
        Eq. 9-11 on the nodes [N/m^3]."""
        s = self.z / self.dz
        j = np.minimum(s.astype(int), self.n - 1)
        w = s - j
        ug = np.where(self.z > 0, (1 - w) * u[j] + w * u[np.minimum(j + 1, self.n)], 0.0)
        ru = np.abs(ug) * self.d / NU
        with np.errstate(divide="ignore", invalid="ignore"):
            cd_w = np.where(ru > 0, (math.sqrt(0.5) * np.sqrt(np.abs(ug)) + np.sqrt(24 * NU / self.d)) ** 2, 0.0)
        f = math.pi / 8 * RHO * self.d**2 * np.where(ru > 0, cd_w, 24 * NU / self.d) * ug  # Cd |w| w
        return (self.W @ (f / self.vol)) / (1 - self.phi)

    def mixing_length(self, u):
        """Eq. 13 at dz/2, then Eq. 8 marched up with |u_j| (the authors' itter_l), each cell solved by brentq;
        without ``absolute``, l stays where u_j <= 0."""
        dz, l = self.dz, np.zeros(self.n)
        z0 = dz / 2
        l[0] = KAPPA * z0 * (1 - math.exp(-z0 * self.u_star / (RVD * NU)))
        for j in range(1, self.n):
            lp, uj = l[j - 1], (abs(u[j]) if self.absolute else u[j])
            if uj <= 0 or abs(u[j]) < self.still:
                l[j] = lp
                continue
            fun = lambda x: x - lp - KAPPA_T * dz * (1 - math.exp(-math.sqrt(uj * (lp + x) / (2 * NU * RC))))  # noqa
            l[j] = brentq(fun, lp, lp + KAPPA_T * dz + 1e-30, xtol=1e-16, rtol=1e-15) if fun(lp + KAPPA_T * dz) > 0 \
                else lp + KAPPA_T * dz
        return l

    def residual(self, u_inner):
        """R_j = (tau_{j+1/2} - tau_{j-1/2})/dz - Fd_j at nodes 1..n, u_0 = 0, tau at the top rho u*^2."""
        u = np.concatenate([[0.0], u_inner])
        l = self.mixing_length(u)
        g = np.diff(u) / self.dz
        tau = np.append(RHO * (NU + l**2 * np.abs(g)) * g, RHO * self.u_star**2)
        return (tau[1:] - tau[:-1]) / self.dz - self.drag(u)[1:]


@pytest.fixture(scope="module")
def steady(bed):
    sim = build_simulation(load_scene(overrides=SMALL), grains=bed, observers=[])
    return sim


def test_the_steady_start_satisfies_the_discrete_steady_equations(steady):
    sim = steady
    eq = Equations(sim.G[Z], sim.G[D], sim.params.lx, sim.dz, sim.nz, sim.u_star)
    scale = RHO * sim.u_star**2 / sim.dz
    r = eq.residual(sim.u_initial[1:])
    assert np.max(np.abs(r)) / scale < 1e-6
    bed_drag = np.sum(eq.drag(sim.u_initial)[1:]) * sim.dz / (RHO * sim.u_star**2)
    assert bed_drag == pytest.approx(1.0, abs=1e-4)
    # the package's own accounting agrees with this one
    assert sim.initial_residual < 1e-6 and sim.initial_bed_drag == pytest.approx(bed_drag, abs=1e-6)
    # and the check has teeth: the particle-free start over the same bed is far from steady
    from saltation.laws.flow import steady_profile

    u0, _ = steady_profile(sim.nz, sim.dz, sim.z_bed, sim.u_star, NU, sim.coupler.mixing_length)
    assert np.max(np.abs(eq.residual(u0[1:]))) / scale > 1e-2


def test_the_steady_start_matches_an_independent_steady_solve(steady):
    sim = steady
    eq = Equations(sim.G[Z], sim.G[D], sim.params.lx, sim.dz, sim.nz, sim.u_star)
    # a start of our own: a log law over the bed surface, u*/kappa ln(1 + (z - z_b)/1e-4 m)
    z = np.arange(sim.nz + 1) * sim.dz
    guess = np.where(z > sim.z_bed, sim.u_star / KAPPA * np.log1p(np.maximum(z - sim.z_bed, 0.0) / 1e-4), 0.0)
    scale = RHO * sim.u_star**2 / sim.dz
    sol = root(lambda v: eq.residual(v) / scale, guess[1:], method="hybr", options={"xtol": 1e-12})
    if not np.max(np.abs(eq.residual(sol.x))) / scale < 1e-8:
        # Newton from the log law may stall on the bed's stiff drag: march the same equations in time
        # first (rho du/dt = residual, scipy's BDF), well past the ~0.4 s diffusion time of the 2 cm
        # grid, then Newton from there
        from scipy.integrate import solve_ivp

        march = solve_ivp(lambda t, v: eq.residual(v) / RHO, (0.0, 20.0), guess[1:], method="BDF",
                          rtol=1e-8, atol=1e-10)
        assert march.success, march.message
        sol = root(lambda v: eq.residual(v) / scale, march.y[:, -1], method="hybr", options={"xtol": 1e-12})
    assert np.max(np.abs(eq.residual(sol.x))) / scale < 1e-8, sol.message
    above = z[1:] > sim.z_bed
    assert above.sum() > 80
    np.testing.assert_allclose(sim.u_initial[1:][above], sol.x[above], rtol=1e-3)


def test_the_published_start_is_300_dem_steps_over_the_authors_bed_surface(bed):
    runs = {}
    for every in (1, 10):
        sc = load_scene(overrides=SMALL + ["flow.initial.mode=published", f"flow.update_interval={every}"])
        runs[every] = build_simulation(sc, grains=bed, observers=[])
    a, b = runs[1], runs[10]
    assert a.spinup_time == pytest.approx(300 * a.dt, rel=1e-12) and a.dt == b.dt
    np.testing.assert_array_equal(a.u_initial, b.u_initial)  # whatever the update interval
    # the authors' bed surface: walking up from the floor, the first node whose Phi is <= 0.4
    eq = Equations(a.G[Z], a.G[D], a.params.lx, a.dz, a.nz, a.u_star, phi_max=1.0)
    first = int(np.flatnonzero(eq.phi <= 0.4)[0])
    assert a.z_bed == pytest.approx(first * a.dz, rel=1e-12)
    # 0.5 ms of flow over still grains is far from the steady state (the paper's start)
    assert a.initial_residual > 1e-2


class _OtherStress(__import__("saltation").laws.flow.MixingLengthFlow):
    """The paper's flow model, declared as one whose stress the steady start may not assume."""

    name = "test-other-stress"
    stress_form = "other"


def test_a_flow_model_with_another_stress_gets_the_plain_march(bed):
    """Without the mixing-length stress the spin-up does no Newton step for it and stops when the wind no
    longer changes; here (the same kernel after all) it must still end near the steady state."""
    sc = load_scene(overrides=SMALL + [f"flow.model={__name__}:_OtherStress", "flow.initial.time_step=1 ms",
                                       "flow.initial.tolerance=1e-8"])
    sim = build_simulation(sc, grains=bed, observers=[])
    assert not sim.params.newton and math.isnan(sim.initial_residual)
    eq = Equations(sim.G[Z], sim.G[D], sim.params.lx, sim.dz, sim.nz, sim.u_star)
    r = np.max(np.abs(eq.residual(sim.u_initial[1:]))) / (RHO * sim.u_star**2 / sim.dz)
    assert r < 1e-3  # the change criterion bounds rho du/dt, the residual of the march, by 1e-8 rho u*^2/dz


def test_the_start_without_the_absolute_wind_holds_l_where_the_wind_reverses(bed):
    """flow.mixing_length.absolute_wind = false (l held constant across a node where u_j <= 0, instead of the
    authors' |u_j|): the steady start satisfies the discrete steady equations written with that choice, to
    the same 1e-6 as the default's; and the choice is what the residual tests (the default's start does not
    satisfy the held equations where the start wind reverses, nor the held start the |u| ones)."""
    held = build_simulation(load_scene(overrides=[*SMALL, "flow.mixing_length.absolute_wind=false"]), grains=bed,
                            observers=[])
    assert held.coupler.mixing_length.absolute_wind is False and held.mp[-1] == 0.0
    scale = RHO * held.u_star**2 / held.dz
    eq_held = Equations(held.G[Z], held.G[D], held.params.lx, held.dz, held.nz, held.u_star, absolute=False)
    assert np.max(np.abs(eq_held.residual(held.u_initial[1:]))) / scale < 1e-6
    default = build_simulation(load_scene(overrides=SMALL), grains=bed, observers=[])
    assert default.mp[-1] == 1.0
    if np.any(default.u_initial[1:] < 0) or np.any(held.u_initial[1:] < 0):
        eq_abs = Equations(held.G[Z], held.G[D], held.params.lx, held.dz, held.nz, held.u_star, absolute=True)
        assert np.max(np.abs(eq_abs.residual(held.u_initial[1:]))) / scale > 1e-6
    else:  # no reversed node over this bed: both choices give the same start
        np.testing.assert_array_equal(default.u_initial, held.u_initial)


def test_a_march_that_stalls_falls_back_to_still_air_inside_the_bed(bed, steady, monkeypatch):
    """A steady march that has stalled by flow.initial.max_time goes on with l held across the nodes of still
    air (|u_j| < 1e-5 u*, docs/physics.md Sec. 23): its start then satisfies the steady equations written here
    with that hold to 1e-6 (and not the equations without it: the hold is what it solves), every node held
    lies inside the bed, the run says so, and the start is the converged start's within 2e-3 above the bed
    (6.5e-4 measured). A stall is rare and costly to reach over a bed (two of the 25 sigma_phi = 0 starts with
    |u| of the mixing-abs campaign); here the march is stopped early (12 s, where the default converges in
    21 s over this bed) and declared stalled, so that the fallback must finish it. With a tolerance no march
    reaches, the error names flow.initial.max_time."""
    from saltation.core.errors import SimulationError
    from saltation.engine import initial_flow
    from saltation.engine.initial_flow import STILL_AIR

    with pytest.raises(SimulationError, match=r"\); raise flow.initial.max_time or the tolerance"):
        # not stalled: still converging when it is stopped, so the error, not the fallback
        build_simulation(load_scene(overrides=[*SMALL, "flow.initial.max_time=12 s"]), grains=bed, observers=[])
    monkeypatch.setattr(initial_flow, "stalled", lambda history: True)
    short = build_simulation(load_scene(overrides=[*SMALL, "flow.initial.max_time=12 s"]), grains=bed, observers=[])
    assert steady.initial_note is None and steady.spinup_time > 13.0  # the default converged, after 12 s
    note = short.initial_note
    assert note is not None and "flow.initial.tolerance" in note and "all inside the bed" in note
    still = STILL_AIR * short.u_star
    eq = Equations(short.G[Z], short.G[D], short.params.lx, short.dz, short.nz, short.u_star, still=still)
    scale = RHO * short.u_star**2 / short.dz
    assert np.max(np.abs(eq.residual(short.u_initial[1:]))) / scale < 1e-6
    plain = Equations(short.G[Z], short.G[D], short.params.lx, short.dz, short.nz, short.u_star)
    assert np.max(np.abs(plain.residual(short.u_initial[1:]))) / scale > 1e-5  # 1.3e-3 measured
    held = np.flatnonzero(np.abs(short.u_initial[1:]) < still) + 1
    assert f"the {held.size} nodes" in note
    assert held.size > 0 and np.all(eq.phi[held] > 0.3)  # inside the bed: above z_b's volume fraction
    z = np.arange(short.nz + 1) * short.dz
    above = z > short.z_bed
    np.testing.assert_allclose(short.u_initial[above], steady.u_initial[above], rtol=2e-3)
    with pytest.raises(SimulationError, match="stalled, and did not converge .* either; raise flow.initial.max_time"):
        build_simulation(load_scene(overrides=[*SMALL, "flow.initial.max_time=12 s", "flow.initial.tolerance=1e-15"]),
                         grains=bed, observers=[])


def test_a_march_has_stalled_when_its_last_quarter_does_not_halve_its_residual():
    from saltation.engine.initial_flow import stalled

    assert not stalled(1e-2 * 0.9 ** np.arange(400))  # slow but steady: a factor 0.9^100 per quarter
    assert not stalled(1e-2 * 0.9972 ** np.arange(1000))  # 0.9972^250 = 0.496: still halving each quarter
    assert stalled(1e-2 * 0.9975 ** np.arange(1000))  # 0.9975^250 = 0.535: no longer
    cycle = np.r_[np.geomspace(2.4, 4e-5, 200), np.tile([3.80195e-5, 3.80221e-5], 400)]  # the mixing-abs bed's
    assert stalled(cycle)
    assert not stalled([1.0, 0.5, 0.4])  # too short to tell


def test_a_resumed_run_keeps_the_note_of_its_fallback_start(bed, monkeypatch, tmp_path):
    """The start's note is not in the checkpoint's state (the simulation's state is what the step needs) but in
    the run folder's run.json: a run resumed from its checkpoint writes the same initial_flow_note as the run
    that made it, and a run whose start converged writes none."""
    import xarray as xr

    from saltation.application.runs import run_to_file
    from saltation.engine import initial_flow

    monkeypatch.setattr(initial_flow, "stalled", lambda history: True)
    keep = ["output.checkpoint_interval=0.5 ms", "output.keep_checkpoints=true"]
    scene = load_scene(overrides=[*SMALL, "flow.initial.max_time=12 s", *keep])
    out = tmp_path / "run.nc"
    first = run_to_file(scene, out, grains=bed, progress=False)
    note = first.simulation.initial_note
    assert note and first.dataset.attrs["initial_flow_note"] == note
    again = run_to_file(scene, out, grains=bed, resume=True, progress=False)
    assert again.resumed_from is not None and again.resumed_from > 0
    with xr.open_dataset(out) as ds:
        assert ds.attrs["initial_flow_note"] == note
    plain = run_to_file(load_scene(overrides=[*SMALL, *keep]), tmp_path / "plain.nc", grains=bed, progress=False)
    assert plain.simulation.initial_note is None and "initial_flow_note" not in plain.dataset.attrs
