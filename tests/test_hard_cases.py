"""Numerical stability on hard cases (docs/accuracy.md, "Hard cases").

Each case either runs stably with a bounded, physically right answer, or is
refused with a message that says why and what to change.
"""

import math

import numpy as np
import pytest

from saltation import load_scene
from saltation.kernels import loops
from saltation import build_simulation
from saltation.application.bed import sample_diameters
from saltation.core.errors import SceneError
from saltation.laws.contact import LinearSpringDashpot
from saltation.laws.flow import MixingLengthFlow, semi_implicit_kernel, shear_stress, steady_profile
from saltation.laws.mixing import Duran2012MixingLength

from conftest import VACUUM, grains, simulation

LAW = LinearSpringDashpot()
RHO = 2700.0


def mass(d):
    return RHO * math.pi / 6 * d**3


def _head_on(d1, d2, v, *overrides):
    """Two grains approaching along x at relative speed v; returns the simulation after the collision and the
    largest overlap seen."""
    gap = 0.5 * (d1 + d2) + 2e-7
    g = grains([0.010, 0.010 + gap], [0.05, 0.05], [d1, d2],
               vx=[v * mass(d2) / (mass(d1) + mass(d2)), -v * mass(d1) / (mass(d1) + mass(d2))])
    sim = simulation(g, "contact.friction=inf", "run.max_overlap=10", *overrides)
    tc = LAW.collision_time(mass(d1) * mass(d2) / (mass(d1) + mass(d2)))
    dmax = 0.0
    for _ in range(int(3 * tc / sim.dt) + 10):
        sim.advance(1)
        G = sim.G
        dmax = max(dmax, 0.5 * (d1 + d2) - (G[loops.X, 1] - G[loops.X, 0]))
    return sim, dmax


@pytest.mark.parametrize("fraction, tol", [(None, 0.09), (0.0125, 0.01)])
def test_two_smallest_grains_head_on_at_5_m_s(fraction, tol):
    """The two smallest grains of the sigma_phi = 0.5 paper sample (about 51 um) meet head-on at 5 m/s:
    they do not pass through each other, the overlap stays below a third of the diameter (the spring's
    undamped estimate v sqrt(m_eff/k) is 0.3 d), momentum is kept to round-off and the rebound speed is the
    closed-form restitution (e = 0.19 for this strongly damped pair) within the time-discretisation error
    measured in docs/accuracy.md: up to 0.08 at the default dt = t_c/10 (it depends on where in a step the
    contact starts), 0.009 at t_c/80."""
    d = np.sort(sample_diameters(load_scene(None, ["grains.size.sigma_phi=0.5"])))
    d1, d2 = float(d[0]), float(d[1])
    v = 5.0
    sim, dmax = _head_on(d1, d2, v, *([] if fraction is None else [f"run.time_step={fraction}"]))
    G = sim.G
    assert G[loops.X, 1] > G[loops.X, 0]  # still in order: no tunnelling
    assert dmax < 0.33 * min(d1, d2)
    m1, m2 = mass(d1), mass(d2)
    assert m1 * G[loops.VX, 0] + m2 * G[loops.VX, 1] == pytest.approx(0.0, abs=1e-15 * m1 * v)
    m_eff = m1 * m2 / (m1 + m2)
    e = (G[loops.VX, 1] - G[loops.VX, 0]) / v
    assert e == pytest.approx(LAW.restitution(m_eff), abs=tol)


def test_ten_to_one_size_ratio_contact():
    """A 50 um grain hits a 500 um grain at 2 m/s: the small one bounces back, momentum is kept, and the
    restitution is that of the pair's effective mass (nearly the small grain's) within 0.03."""
    d1, d2 = 500e-6, 50e-6
    v = 2.0
    sim, dmax = _head_on(d1, d2, v)
    G = sim.G
    m1, m2 = mass(d1), mass(d2)
    assert G[loops.X, 1] > G[loops.X, 0]
    assert dmax < 0.5 * d2
    assert m1 * G[loops.VX, 0] + m2 * G[loops.VX, 1] == pytest.approx(0.0, abs=1e-14 * m2 * v)
    m_eff = m1 * m2 / (m1 + m2)
    e = (G[loops.VX, 1] - G[loops.VX, 0]) / v
    assert e == pytest.approx(LAW.restitution(m_eff), abs=0.03)
    assert G[loops.VX, 1] > 0  # the small grain moves back the way it came


def test_pair_across_the_periodic_boundary_feels_the_same_force():
    """A pair straddling x = 0 = Lx gives exactly the forces and torques of the same pair in mid-domain."""
    d = [300e-6, 200e-6]
    dx, dz = 0.2e-3, 0.15e-3  # overlapping by about 0.5 * (d1 + d2) - 0.25 mm
    Lx = 0.025
    out = []
    for x0 in (Lx - 0.05e-3, 0.0125):
        g = grains([x0, (x0 + dx) % Lx], [0.05, 0.05 + dz], d, vx=[0.3, -0.1], vz=[0.0, 0.2], omega=[10.0, -5.0])
        sim = simulation(g)
        sim._initial_forces()
        out.append(sim.user_rows([loops.FX, loops.FZ, loops.TQ])[:, :2])  # the engine sorts them by cell
    assert np.any(out[0] != 0)
    assert np.allclose(out[0], out[1], rtol=1e-9, atol=0)


def test_grains_crossing_the_periodic_boundary_keep_their_contacts():
    """A row of touching grains drifting in +x through x = Lx for several list rebuilds: momentum is kept,
    every grain stays inside [0, Lx), and the row neither flies apart nor interpenetrates."""
    n = 8
    d = 250e-6
    Lx = 0.025
    x = (Lx - 3 * d + np.arange(n) * 0.999 * d) % Lx
    g = grains(x, np.full(n, 0.05), np.full(n, d), vx=np.full(n, 2.0))
    sim = simulation(g)
    p0 = np.sum(sim.G[loops.M, :n] * sim.G[loops.VX, :n])
    sim.advance(4000)  # 2 m/s for 4000 steps: several mm, many rebuilds
    G = sim.G
    assert np.all((G[loops.X, :n] >= 0) & (G[loops.X, :n] < Lx))
    assert np.sum(G[loops.M, :n] * G[loops.VX, :n]) == pytest.approx(p0, rel=1e-12)
    assert sim.stats[loops.ST_REBUILDS] > 2
    assert np.allclose(G[loops.Z, :n], 0.05)


def test_grain_launched_above_the_flow_top_feels_no_drag_and_comes_back():
    """A grain thrown upward from above Lz keeps its horizontal speed while above the grid (no drag there,
    published code) and falls back into the flow; the run stays finite."""
    g = grains([0.01], [0.21], [250e-6], vx=[1.0], vz=[0.5])
    # the floor is on (the grain, at 0.21 m falling from at most 0.24 m, never reaches it in these 0.2 s): the
    # paper scene's composition, compiled once for many tests
    sim = simulation(g, base=["contact.floor=true", "run.progress=false", "bed.cache=false",
                              "flow.model=mixing-length", "flow.shields=0.04", "run.time_step=20 us"])
    sim.u[:] = np.linspace(0.0, 8.0, sim.nz + 1)
    sim._initial_forces()
    above = []
    for _ in range(400):
        sim.advance(25)
        if sim.G[loops.Z, 0] > sim.sp[loops.SP_ZTOP]:
            above.append(sim.G[loops.VX, 0])
    assert len(above) > 5
    assert np.allclose(above, 1.0, rtol=0, atol=1e-12)
    assert sim.G[loops.Z, 0] < sim.sp[loops.SP_ZTOP]  # back in the flow, accelerated by it
    assert sim.G[loops.VX, 0] > 1.0
    assert np.all(np.isfinite(sim.u))


def test_heavy_initial_overlaps_are_refused_or_relax_when_allowed():
    """Grains placed overlapping by 30 % are refused (key, limit and the pair in the message); with the limit
    raised they are pushed apart by the springs, damped, without a blow-up."""
    d = 250e-6
    g = grains([0.010, 0.010 + 0.7 * d, 0.010 + 1.4 * d], [0.05] * 3, [d] * 3)
    with pytest.raises(SceneError) as info:
        simulation(g)
    msg = str(info.value)
    assert msg.startswith("grains.overlap_limit = ") and "grains 0 and 1" in msg and "30.0%" in msg
    sim = simulation(g, "grains.overlap_limit=0.5", "contact.friction=inf")
    sim.advance(20000)
    G = sim.G
    gaps = np.diff(G[loops.X, :3]) - d
    assert np.all(gaps > -0.05 * d)  # relaxed (the attractive damping tail can leave a slight overlap)
    speeds = np.abs(G[loops.VX, :3])
    assert np.all(np.isfinite(speeds)) and speeds.max() < 1.0  # spring energy 3 k (0.3 d)^2 / 2 -> < 1 m/s


def test_time_step_above_the_stability_limit_is_refused_with_the_limit():
    """As a fraction of t_c too: 0.7 t_c is above the central-difference limit (about 0.6 t_c here)."""
    g = grains([0.01, 0.0103], [0.05, 0.05], [250e-6, 250e-6])
    with pytest.raises(SceneError) as info:
        simulation(g, "run.time_step=0.7")
    msg = str(info.value)
    assert msg.startswith("run.time_step = 0.7: expected a time step below the stability limit")
    limit = LAW.stability_limit(mass(250e-6) / 2)
    assert f"limit {limit:.3g} s" in msg and "d = 250.0 um" in msg


def test_zero_wind_leaves_the_bed_at_rest():
    """Theta = 0: the settled paper bed under still air stays at rest for 20 ms (no grain faster than 1 mm/s,
    the air only dragged along by their creep)."""
    sc = load_scene(None, ["flow.shields=0", "run.duration=20 ms", "run.progress=false",
                           "output.checkpoint_interval=0 s", "grains.size.sigma_phi=0.5"])
    sim = build_simulation(sc, observers=[], progress=False)
    assert np.all(sim.u == 0)
    sim.advance(sim.total_steps)
    G = sim.G
    v = np.hypot(G[loops.VX, : sim.nm], G[loops.VZ, : sim.nm])
    assert v.max() < 1e-3
    assert np.abs(sim.u).max() < 1e-3  # only what the creeping grains drag along (two-way coupling)


@pytest.mark.parametrize("dt", [1e-3, 0.1, 10.0])
def test_flow_solver_is_stable_at_huge_time_steps(dt):
    """The semi-implicit scheme (App. A) from a wind 40 % too strong, with a drag sink near the bed, at flow
    steps up to 10 s (10^7 DEM steps): u stays finite, non-negative and below its start, and settles to a
    profile whose stress above the sink is rho_f u_*^2 (1 %) in 20000 steps. (At long steps the eddy viscosity,
    lagged by one step, converges more slowly near the top, but without overshoot.)"""
    n, dz, u_star, nu, rho = 1000, 2e-4, 0.4, 1.4e-5, 1.225
    mix = Duran2012MixingLength()
    u_s, l = steady_profile(n, dz, 0.0, u_star, nu, mix)
    u = 1.4 * u_s
    top = u.max()
    fp = MixingLengthFlow().kernel_parameters(rho, nu, u_star, dz)
    mp = mix.parameters()
    Fd = np.zeros(n + 1)
    beta = np.zeros(n + 1)
    beta[1:20] = 50.0  # a resting-grain drag sink, implicit, in the lowest 4 mm [kg/m^3/s]
    work = np.zeros((4, n + 1))
    for _ in range(20000):  # at least 20 s of flow time; at long steps the lagged eddy viscosity needs the count
        semi_implicit_kernel(fp, u, l, Fd, beta, dt, work)
        Duran2012MixingLength.kernel(mp, u, l, dz, nu, u_star, False)
        assert np.all(np.isfinite(u)) and u.min() >= 0 and u.max() <= top * (1 + 1e-12)
    tau = shear_stress(u, l, dz, rho, nu)
    assert np.allclose(tau[40:-1], rho * u_star**2, rtol=0.01)


def test_widest_sample_under_the_strongest_wind_stays_bounded():
    """sigma_phi = 0.5 at Theta = 0.07 (the hardest member of the paper's campaign) for 0.25 s from its settled
    bed (the splash of the start: the strongest first impacts, and grains launched into the fastest wind): the
    run completes (no overlap beyond run.max_overlap, no non-finite state), every snapshot is finite,
    no grain is faster than the fastest wind plus the free-fall speed over the domain height (the drag and
    gravity are the only sources of grain energy; contacts only dissipate), and the grains are in transport."""
    sc = load_scene(None, ["flow.shields=0.07", "grains.size.sigma_phi=0.5", "run.duration=0.25 s",
                           "output.checkpoint_interval=0 s", "run.progress=false", "output.snapshot_interval=25 ms"])
    sim = build_simulation(sc, progress=False)
    u_max = float(sim.u.max())
    ds = sim.run()
    vx, vz = ds["grain_vx"].values, ds["grain_vz"].values
    assert np.all(np.isfinite(vx)) and np.all(np.isfinite(vz)) and np.all(np.isfinite(ds["wind_speed"].values))
    bound = u_max + math.sqrt(2 * 9.81 * 0.2)
    assert np.hypot(vx, vz).max() < bound
    assert float(ds["total_flux"].sel(window="transient")) > 0


def test_a_too_deep_overlap_is_counted_instead_of_stopping_with_overlap_action_count():
    """Two 250 um grains meeting head-on at 5 m/s overlap by 0.94 of their contact distance (the paper's soft
    spring; at 6 m/s their centres would cross and they would pass through each other): with run.overlap_action = "stop" the run ends naming both grains; with "count" it
    goes on, the grains separate (they have not passed through each other: their order is kept), momentum is
    kept, and the contact evaluations beyond the limit and the largest overlap are recorded."""
    from saltation.core.errors import SimulationError

    d = 250e-6
    g = grains([0.010, 0.010 + d + 2e-7], [0.05, 0.05], [d, d], vx=[2.5, -2.5])
    sim = simulation(g, "contact.friction=inf")
    with pytest.raises(SimulationError, match=r"overlap beyond run.max_overlap = 0.9 of the contact distance"):
        sim.advance(200)
    sim = simulation(g, "contact.friction=inf", "run.overlap_action=count")
    sim.advance(200)
    G = sim.G
    assert sim.stats[loops.ST_DEEP] > 0
    largest = sim.stats[loops.ST_DEEPMAX] * 1e-6
    assert 0.9 < largest < 1.0
    assert G[loops.X, 1] > G[loops.X, 0] and G[loops.VX, 1] > G[loops.VX, 0]  # apart and separating
    assert G[loops.M, 0] * G[loops.VX, 0] + G[loops.M, 1] * G[loops.VX, 1] == pytest.approx(0, abs=1e-20)
