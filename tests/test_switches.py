"""Scene switches that change the model: the frozen wind, the published start, a law swapped by one --set, a
built-in law parameter reaching the compiled kernel, and the cross-checks between domain, grid and bed keys.

Each test asserts what the switch does (an independent computation, a closed form or a stated behaviour),
not only that the run goes through.
"""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
import tomllib

import numpy as np
import pytest
import xarray as xr
from scipy.integrate import solve_ivp

from saltation import SceneError, build_simulation, load_scene
from saltation.application.bed import sample_diameters, unsettled_sample
from saltation.kernels import layout
from saltation.laws.contact import LinearSpringDashpot
from saltation.laws.flow import steady_profile
from saltation.laws.mixing import Duran2012MixingLength

from conftest import grains, simulation

RHO_F, NU, RHO_P = 1.225, 1.4e-5, 2700.0
D = 250e-6

#: a scene small enough to settle its bed in about a second: 30 mobile grains over a 20-grain fixed row
SMALL = ["grains.count=30", "bed.fixed_count=20", "domain.length=5 mm", "bed.cache=false",
         "bed.placement_height=5 mm", "run.progress=false", "bed.max_settle_time=0.5 s",
         "bed.min_settle_time=0.01 s", "flow.shields=0.06", "run.duration=2 ms", "output.checkpoint_interval=0 s",
         "output.profile_interval=1 ms", "output.snapshot_interval=1 ms"]


def mass(d):
    return RHO_P * math.pi / 6 * d**3


def drag_x(slip, d, cd_inf=0.5, ru_c=24.0):
    """Eq. 3 with Eq. 5 written out here, for a purely horizontal slip ``slip`` [m/s]: the force [N]."""
    ru = abs(slip) * d / NU
    cd = (math.sqrt(cd_inf) + math.sqrt(ru_c / ru)) ** 2
    return math.pi / 8 * RHO_F * d * d * cd * abs(slip) * slip


def lattice_bed(columns=20, layers=5, d=D):
    """A square packing of touching grains (no overlap) on a fixed row at z = 0, over Lx = columns * d."""
    x = np.tile((np.arange(columns) + 0.5) * d, layers)
    z = np.repeat(np.arange(layers) * d, columns)
    return grains(x, z, np.full(x.size, d), fixed=z == 0)


def saltation(*args, **kw):
    return subprocess.run([sys.executable, "-m", "saltation", *map(str, args)], capture_output=True, text=True, **kw)


# -- 1a. flow.model = "frozen" --------------------------------------------------------------------------------

#: the floor is on although no grain reaches it (a grain resting in a pocket of the fixed row sits 0.87 D above the
#: row's centres, the floor acts below D/2): with it the compositions are those of other frozen and coupled scenes
#: of the suite, compiled once for all of them
FROZEN_BASE = ["domain.gravity=0 m/s^2", "flow.shear_velocity=0.4 m/s", "contact.floor=true", "run.progress=false",
               "bed.cache=false", "domain.length=5 mm"]


def _frozen_case(model, *overrides):
    """A fixed row, four grains flying fast through the lowest millimetres (they collide with the row and
    carry momentum the wind would lose in a coupled flow), and one probe grain at rest at z = 20 mm."""
    n_fix = 20
    xf = (np.arange(n_fix) + 0.5) * D
    xm = [0.5e-3, 1.5e-3, 2.5e-3, 3.5e-3]
    zm = [0.6e-3, 1.0e-3, 1.4e-3, 0.8e-3]
    vxm = [3.0, 2.0, 4.0, 2.5]
    vzm = [-1.0, -0.5, 0.3, -2.0]
    x = np.concatenate([xm, [2.0e-3], xf])
    z = np.concatenate([zm, [0.02], np.zeros(n_fix)])
    vx = np.concatenate([vxm, [0.0], np.zeros(n_fix)])
    vz = np.concatenate([vzm, [0.0], np.zeros(n_fix)])
    fixed = np.arange(x.size) >= 5
    g = grains(x, z, np.full(x.size, D), vx=vx, vz=vz, fixed=fixed)
    sc = load_scene(overrides=[*FROZEN_BASE, f"flow.model={model}", *overrides])
    return build_simulation(sc, grains=g, observers=[], prepare_flow=True, progress=False)


@pytest.mark.parametrize("cd_inf", [None, 1.0])
def test_frozen_wind_never_changes_but_grains_feel_its_drag(cd_inf):
    """flow.model = "frozen": the wind is the particle-free steady profile over z_b for the whole run, bit for
    bit, although grains move and collide in it; the probe grain, at rest in that wind at a fixed height
    (g = 0), is accelerated exactly as Eq. 3-5 say (with the scene's drag.cd_inf when it is set)."""
    extra = [] if cd_inf is None else [f"drag.cd_inf={cd_inf}"]
    cd = 0.5 if cd_inf is None else cd_inf
    sim = _frozen_case("frozen", *extra)
    assert sim.dp[2] == cd  # the drag parameter array of the compiled kernel: (rho_f, nu, Cd_inf, Ru_c)
    # the start is steady_profile over the bed surface (docs/physics.md Sec. 23, step 2: the frozen wind)
    u_ref, _ = steady_profile(sim.nz, sim.dz, sim.z_bed, sim.u_star, NU, sim.coupler.mixing_length)
    assert np.array_equal(sim.u, u_ref)
    u0 = sim.u.copy()
    z_probe = float(sim.G[layout.Z, 4])
    u_probe = float(np.interp(z_probe, sim.z, u0))  # the kernel interpolates the wind linearly between nodes
    assert u_probe > 5.0  # well inside the boundary layer: a strong drag on the probe
    x_start = sim.G[layout.X, :4].copy()
    steps = 300
    sim.advance(steps)
    assert np.array_equal(sim.u, u0)  # exactly: nothing ever writes the frozen wind
    assert np.all(sim.G[layout.X, :4] != x_start)  # the flying grains did move
    assert sim.G[layout.Z, 4] == z_probe  # no vertical slip, no gravity: the probe keeps its height
    # Position Verlet evaluates velocity-dependent forces with the start-of-step velocity
    # (kernels/integrators.py), so the probe's velocity follows v <- v + dt f(u - v)/m exactly.
    m = sim.G[layout.M, 4]
    v = 0.0
    for _ in range(steps):
        v += sim.dt * drag_x(u_probe - v, D, cd_inf=cd) / m
    assert sim.G[layout.VX, 4] == pytest.approx(v, rel=1e-10)  # the same recurrence in another order: round-off
    # and the ODE m dv/dt = f(u - v): the scheme is first order in the drag, dt/tau ~ 2e-4 here, so 1e-3
    sol = solve_ivp(lambda t, y: [drag_x(u_probe - y[0], D, cd_inf=cd) / m], (0, steps * sim.dt), [0.0],
                    rtol=1e-11, atol=1e-14)
    assert sim.G[layout.VX, 4] == pytest.approx(sol.y[0, -1], rel=1e-3)
    assert sim.G[layout.VX, 4] > 0.2  # a real acceleration, not round-off


def test_frozen_wind_differs_from_the_coupled_one_in_the_same_case():
    """The control of the test above: the same grains under flow.model = "mixing-length" change the wind
    (the flow steps and the grains' drag act on it), so the bit-for-bit equality is not vacuous."""
    sim = _frozen_case("mixing-length", "flow.initial.mode=published", "flow.initial.spinup_steps=0")
    u0 = sim.u.copy()
    sim.advance(300)
    assert not np.array_equal(sim.u, u0)


def test_frozen_output_records_the_same_wind_at_every_time():
    """The profile records of a frozen run all equal the initial wind, which is also the output's
    initial_wind_speed."""
    from saltation.observe.observers import ProfileRecorder

    sim = _frozen_case("frozen")
    sim.observers.append(ProfileRecorder(interval=1e-3))
    ds = sim.run(duration=4e-3)
    w = ds["wind_speed"].values
    assert w.shape[0] == 4  # t = 0 and every 63 steps (1 ms rounded to whole steps of 15.9 us) before 4 ms
    assert np.all(w == ds["initial_wind_speed"].values[None, :])


# -- 1b. flow.initial.mode = "published" -------------------------------------------------------------------------

PUBLISHED_BASE = ["domain.length=5 mm", "run.progress=false", "bed.cache=false", "flow.shields=0.04"]


def _start(*overrides):
    sc = load_scene(overrides=[*PUBLISHED_BASE, *overrides])
    sim = build_simulation(sc, grains=lattice_bed(), observers=[], progress=False)
    ds = sim.run(duration=0.0)
    return sim, ds


@pytest.mark.parametrize("steps, interval", [(300, 10), (50, 3)])
def test_published_spinup_time_is_steps_times_the_flow_step(steps, interval):
    """flow.initial.mode = "published" spins the flow up for flow.initial.spinup_steps DEM steps of
    run.time_step, whatever flow.update_interval is (as the authors' code; schema and docs/physics.md); the
    output's initial_flow_spinup_time_s is that length, with dt computed here from the closed form of t_c."""
    sim, ds = _start("flow.initial.mode=published", f"flow.initial.spinup_steps={steps}",
                     f"flow.update_interval={interval}")
    law = LinearSpringDashpot()
    m_eff = mass(D) / 2  # two of the smallest (here: all) grains
    t_c = math.pi / math.sqrt(law.stiffness / m_eff - (law.normal_damping / (2 * m_eff)) ** 2)
    dt = 0.1 * t_c  # run.time_step = 0.1 (fraction of t_c) in the paper scene
    assert sim.dt == pytest.approx(dt, rel=1e-12)
    assert ds.attrs["initial_flow_spinup_time_s"] == pytest.approx(steps * dt, rel=1e-12)


def test_published_start_differs_from_the_steady_start():
    """Over the same bed: the short published spin-up stays near its particle-free profile while the steady
    spin-up (the steady state with the grains' drag) slows the wind near the bed and at the top."""
    pub, ds_pub = _start("flow.initial.mode=published")
    std, ds_std = _start("flow.initial.mode=steady")
    # each start has its own bed surface: the paper's highest node with Phi > 0.3, the authors' first node
    # from the floor with Phi <= 0.4 (the lattice's Phi, computed by the package's Eq. 11)
    phi = pub.volume_fraction()
    assert std.z_bed == pub.z[np.flatnonzero(phi > 0.3)[-1]] > 0
    assert pub.z_bed == pub.z[np.flatnonzero(phi <= 0.4)[0]] > 0
    u_free_pub, _ = steady_profile(pub.nz, pub.dz, pub.z_bed, pub.u_star, NU, pub.coupler.mixing_length)
    u_free_std, _ = steady_profile(std.nz, std.dz, std.z_bed, std.u_star, NU, std.coupler.mixing_length)
    u_pub, u_std = ds_pub["initial_wind_speed"].values, ds_std["initial_wind_speed"].values
    assert np.array_equal(u_pub, pub.u_initial) and np.array_equal(u_std, std.u_initial)
    assert not np.allclose(u_pub, u_std, rtol=0.01)
    assert u_std[-1] < 0.99 * u_pub[-1]
    k = int(round(3e-3 / pub.dz))  # z = 3 mm, just above the bed: where the grains' drag acts first
    assert u_std[k] < u_pub[k]
    # 0.5 ms of flow changes the wind only near the bed (eddy diffusion reaches ~ sqrt(kappa u* z t) ~ 1 mm at
    # z = 2 cm): far above it the published start is still its particle-free profile, the steady one is not
    far = pub.z >= 0.02
    assert np.max(np.abs(u_pub - u_free_pub)[far] / u_free_pub[far]) < 1e-3
    assert np.max(np.abs(u_std - u_free_std)[far] / u_free_std[far]) > 1e-2
    assert ds_std.attrs["initial_flow_spinup_time_s"] > 1.0 > 0.1 > ds_pub.attrs["initial_flow_spinup_time_s"]


def test_published_start_with_no_spinup_steps_is_the_particle_free_profile():
    """spinup_steps = 0: the published start is exactly the particle-free profile of step 2 (no flow step)."""
    sim, ds = _start("flow.initial.mode=published", "flow.initial.spinup_steps=0")
    u_free, _ = steady_profile(sim.nz, sim.dz, sim.z_bed, sim.u_star, NU, sim.coupler.mixing_length)
    assert np.array_equal(ds["initial_wind_speed"].values, u_free)
    assert ds.attrs["initial_flow_spinup_time_s"] == 0.0


# -- 1c. a law switched by one --set ----------------------------------------------------------------------------
# The switch is shown with the Hertz-Mindlin plugin of plugins/ (installed by .ci/run, not by the README's install
# line): without it these tests are skipped, saying so.
needs_hertz_mindlin = pytest.mark.skipif(
    importlib.util.find_spec("saltation_hertz_mindlin") is None,
    reason="needs the plugin plugins/saltation-hertz-mindlin (python -m pip install ./plugins/saltation-hertz-mindlin)")


@needs_hertz_mindlin
def test_contact_law_switch_drops_the_paper_keys_and_starts_from_the_new_defaults():
    from saltation_hertz_mindlin import HertzMindlin

    sc = load_scene(overrides=["contact.law=hertz-mindlin"])
    assert isinstance(sc.laws["contact"], HertzMindlin)
    assert sc.laws["contact"] == HertzMindlin()  # every parameter at the plugin's default
    fields = {f.name for f in HertzMindlin.parameter_fields()}
    assert set(sc.tree["contact"]) == {"law", "floor"} | fields
    for key in ("stiffness", "normal_damping", "tangential_damping"):
        assert key not in sc.tree["contact"] and f"contact.{key}" not in sc.si
    # paper.toml writes friction = 0.5 for the linear law; the plugin's own default (also 0.5) is what remains
    assert sc.tree["contact"]["friction"] == HertzMindlin.scene_defaults()["friction"]


@needs_hertz_mindlin
@pytest.mark.parametrize("order", ["switch first", "parameter first"])
def test_contact_law_switch_with_a_parameter_reaches_the_law_and_the_kernel(order):
    from saltation_hertz_mindlin import HertzMindlin

    sets = ["contact.law=hertz-mindlin", "contact.youngs_modulus=5 MPa", "contact.restitution=0.7"]
    if order == "parameter first":
        sets = sets[1:] + sets[:1]
    sc = load_scene(overrides=[*SMALL, *sets])
    law = sc.laws["contact"]
    assert law.youngs_modulus == 5e6 and law.restitution == 0.7 and law.poisson_ratio == 0.25
    sim = build_simulation(sc, progress=False)
    assert np.array_equal(sim.cp, HertzMindlin(youngs_modulus=5e6, restitution=0.7).parameters())
    d_min = float(sim.G[layout.D, : sim.n].min())
    m_eff = mass(d_min) / 2
    # the time step comes from the plugin's collision time of two of the smallest grains (0.1 t_c)
    assert sim.t_c == pytest.approx(law.collision_time(m_eff, d_min / 2), rel=1e-12)
    assert sim.t_c != pytest.approx(LinearSpringDashpot().collision_time(m_eff), rel=0.05)
    ds = sim.run()
    assert ds.attrs["complete"] == 1 and sim.step == int(round(2e-3 / sim.dt))
    assert np.all(np.isfinite(sim.G[[layout.X, layout.Z, layout.VX, layout.VZ, layout.OM], : sim.n]))


@needs_hertz_mindlin
def test_a_stale_parameter_of_the_old_law_is_refused_after_a_switch():
    """The linear law's stiffness given with the switch is not silently ignored: it is an unknown key of the
    new law."""
    with pytest.raises(SceneError) as info:
        load_scene(overrides=["contact.law=hertz-mindlin", "contact.stiffness=5 kg/s^2"])
    assert str(info.value).startswith("contact.stiffness = ") and "unknown key" in str(info.value)
    assert "youngs_modulus" in str(info.value)


@needs_hertz_mindlin
def test_contact_law_switch_on_the_command_line(tmp_path):
    from saltation_hertz_mindlin import HertzMindlin

    out = tmp_path / "out.nc"
    sets = [a for s in [*SMALL, "contact.law=hertz-mindlin", "run.duration=2 ms"] for a in ("--set", s)]
    r = saltation("run", *sets, "-o", out, timeout=300)
    assert r.returncode == 0, r.stderr
    with xr.open_dataset(out) as ds:
        assert ds.attrs["complete"] == 1
        assert ds.attrs["simulated_time_s"] == pytest.approx(2e-3, abs=ds.attrs["time_step"])
        contact = tomllib.loads(ds.attrs["scene"])["contact"]
        d_min = float(ds["grain_diameter"].min())
        t_c = ds.attrs["contact_time_smallest"]
    assert contact["law"] == "hertz-mindlin" and "stiffness" not in contact
    assert contact["youngs_modulus"] == "1 MPa"
    assert t_c == pytest.approx(HertzMindlin().collision_time(mass(d_min) / 2, d_min / 2), rel=1e-12)


def test_size_distribution_switch_gives_one_diameter_and_drops_sigma_phi():
    sc = load_scene(overrides=["grains.size.distribution=monodisperse"])
    assert set(sc.tree["grains"]["size"]) == {"distribution", "d50"}
    assert "grains.size.sigma_phi" not in sc.si
    d = sample_diameters(sc)
    assert d.size == 1500 and np.all(d == 250e-6)  # the monodisperse default d50
    sc = load_scene(overrides=["grains.size.distribution=monodisperse", "grains.size.d50=180 um",
                               "grains.count=40", "bed.fixed_count=20", "domain.length=5 mm",
                               "bed.placement_height=10 mm"])
    g = unsettled_sample(sc)
    assert np.unique(g.d[~g.fixed]).tolist() == [pytest.approx(180e-6, rel=1e-12)]
    assert g.d[~g.fixed].size == 40
    # the default (log-normal) sample of the same seed has many sizes: the switch made the difference
    assert np.unique(sample_diameters(load_scene())).size == 1500
    with pytest.raises(SceneError) as info:
        load_scene(overrides=["grains.size.distribution=monodisperse", "grains.size.sigma_phi=0.3"])
    assert str(info.value).startswith("grains.size.sigma_phi = 0.3: unknown key")


# -- 1d. a built-in law parameter reaches the compiled kernel ----------------------------------------------------

def _contact_time(stiffness):
    """Two 250 um grains head-on at 0.5 m/s in vacuum; the duration of overlap > 0, zero crossings of the
    overlap interpolated linearly between steps."""
    v = 0.5
    g = grains([0.010, 0.010 + D + 2e-6], [0.05, 0.05], [D, D], vx=[v / 2, -v / 2])
    sim = simulation(g, f"contact.stiffness={stiffness} kg/s^2", "contact.friction=inf", "run.time_step=0.5 us")
    t, overlap = [0.0], [D - (sim.G[layout.X, 1] - sim.G[layout.X, 0])]
    while len(t) < 20000 and not (overlap[-1] < 0 < max(overlap)):
        sim.advance(1)
        t.append(sim.time)
        overlap.append(D - (sim.G[layout.X, 1] - sim.G[layout.X, 0]))
    t, overlap = np.array(t), np.array(overlap)
    inside = np.flatnonzero(overlap > 0)
    a, b = inside[0], inside[-1]
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (-overlap[a - 1]) / (overlap[a] - overlap[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * overlap[b] / (overlap[b] - overlap[b + 1])
    return sim, t_out - t_in


def test_contact_stiffness_reaches_the_kernel_and_sets_the_collision_time():
    """contact.stiffness changes the kernel's parameter array and the collision: the measured duration of a
    binary collision is t_c = pi / sqrt(k/m_eff - (nu_n/(2 m_eff))^2) (laws/contact.py, docs/physics.md) for
    Table 1's k and for 4 k. dt = 0.5 us is t_c/318 and t_c/159: the period error of the scheme is
    O((w dt)^2) ~ 1e-4 and the half-step lag of the damping force shifts it by ~zeta w dt/2 < 1e-3, so 2e-3."""
    nu_n = 2.1e-5
    m_eff = mass(D) / 2
    measured = {}
    for k in (4.3, 17.2):
        sim, tc = _contact_time(k)
        assert np.array_equal(sim.cp, LinearSpringDashpot(stiffness=k, friction=math.inf).parameters())
        assert sim.cp[0] == k
        closed = math.pi / math.sqrt(k / m_eff - (nu_n / (2 * m_eff)) ** 2)
        assert tc == pytest.approx(closed, rel=2e-3)
        measured[k] = tc
    assert measured[4.3] == pytest.approx(1.59e-4, abs=0.005e-4)  # the figure quoted in docs/physics.md
    assert measured[4.3] / measured[17.2] == pytest.approx(2.0, rel=0.01)  # ~1/sqrt(k): the damping is weak


@pytest.mark.parametrize("kappa", [0.41, 0.30])
def test_kappa_reaches_the_mixing_kernel_and_sets_the_log_law_slope(kappa):
    """flow.mixing_length.kappa is the first entry of the mixing-length kernel's parameters and sets the
    steady wind: above the buffer layer du/d(ln z) = u_*/kappa. Between 2 cm and 10 cm z u_*/nu > 500, far
    above R_vD = 26 and Rc = 7, so the discrete profile follows the log law to 1 %."""
    sc = load_scene(overrides=["flow.model=frozen", "run.progress=false", "bed.cache=false", "domain.length=5 mm",
                               f"flow.mixing_length.kappa={kappa}"])
    g = grains((np.arange(20) + 0.5) * D, np.zeros(20), np.full(20, D), fixed=np.ones(20, bool))
    sim = build_simulation(sc, grains=g, observers=[], progress=False)
    assert np.array_equal(sim.mp, Duran2012MixingLength(kappa=kappa).parameters()) and sim.mp[0] == kappa
    i, j = int(round(0.02 / sim.dz)), int(round(0.10 / sim.dz))
    slope = (sim.u[j] - sim.u[i]) / math.log(sim.z[j] / sim.z[i])
    assert slope == pytest.approx(sim.u_star / kappa, rel=0.01)


# -- 2. keys that are fine alone but not together ----------------------------------------------------------------

def test_grid_spacing_above_the_domain_height_is_refused():
    with pytest.raises(SceneError) as info:
        load_scene(overrides=["flow.grid_spacing=0.3 m"])
    assert info.value.path == "flow.grid_spacing"
    assert str(info.value).startswith('flow.grid_spacing = "0.3 m": expected a grid spacing no larger than '
                                      'domain.height = 0.2 m')
    # equal is allowed (one cell), and the default scene loads
    assert load_scene(overrides=["flow.grid_spacing=0.2 m"]).si["flow.grid_spacing"] == pytest.approx(0.2)


def test_domain_lower_than_the_placement_height_is_refused_for_a_generated_bed(tmp_path):
    with pytest.raises(SceneError) as info:
        load_scene(overrides=["domain.height=5 cm"])  # the paper scene places its grains below 7 cm
    assert info.value.path == "domain.height"
    assert str(info.value).startswith('domain.height = "5 cm": expected a domain at least as high as '
                                      'bed.placement_height = 0.07 m')
    # not refused when no bed is generated: no mobile grains, or the grains come from a file
    assert load_scene(overrides=["domain.height=5 cm", "grains.count=0"]).si["domain.height"] == pytest.approx(0.05)
    f = tmp_path / "g.csv"
    f.write_text("x,z,d,vx,vz,omega,fixed\n0.001,0.0,0.00025,0,0,0,1\n")
    assert load_scene(overrides=["domain.height=5 cm", f"grains.file={f}"]).si["domain.height"] == pytest.approx(0.05)


def test_default_scene_still_loads():
    sc = load_scene()
    assert sc.si["flow.grid_spacing"] == pytest.approx(2e-4) and sc.si["domain.height"] == pytest.approx(0.2)
    assert sc.si["bed.placement_height"] == pytest.approx(0.07)
