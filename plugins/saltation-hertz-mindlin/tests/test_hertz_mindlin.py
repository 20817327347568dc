"""saltation-hertz-mindlin: the calibration (H4), binary collisions in the engine, a coupled run by name."""

import math
import tomllib

import numpy as np
import pytest
from saltation import SceneError, load_scene
from saltation.kernels import loops
from saltation import build_simulation
from saltation.kernels.state import Grains
from saltation.scene import registry
from saltation.scene.loader import default_scene_text
from scipy.special import beta

from saltation_hertz_mindlin import (ELASTIC_COEFFICIENT, ELASTIC_TAU, HertzMindlin, damping_coefficient,
                                     hertz_mindlin_kernel, restitution_of_damping_ratio, scaled_collision)

RHO = 2700.0
VACUUM = ["flow.model=none", "drag.law=none", "domain.gravity=0 m/s^2", "contact.floor=false",
          "run.progress=false", "bed.cache=false"]


def mass(d):
    return RHO * math.pi / 6 * d**3


def scene(contact: dict, *overrides):
    """The paper scene with its [contact] section replaced (the paper lists the linear law's keys)."""
    tree = tomllib.loads(default_scene_text())
    tree["contact"] = {"law": "hertz-mindlin", **contact}
    return load_scene(tree, list(overrides))


def test_registered_through_its_entry_point():
    impl = registry.implementations("contact_laws")["hertz-mindlin"]
    assert len(impl) == 1 and impl[0].cls is HertzMindlin
    assert impl[0].origin.startswith("saltation-hertz-mindlin ") and impl[0].origin.endswith("(entry point)")
    s = scene({"youngs_modulus": "2 MPa", "restitution": 0.7, "reference_speed": "360 cm/s"})
    law = s.laws["contact"]
    assert isinstance(law, HertzMindlin)
    assert (law.youngs_modulus, law.restitution, law.reference_speed) == (2e6, 0.7, pytest.approx(3.6))
    with pytest.raises(SceneError) as info:
        scene({"youngs_modulus": "2 MPa/s"})
    assert str(info.value) == 'contact.youngs_modulus = "2 MPa/s": expected a pressure [mass]/[length]/[time]^2'
    with pytest.raises(SceneError, match=r"contact.restitution = 1.5: expected a number <= 1"):
        scene({"restitution": 1.5})


@pytest.mark.parametrize("clamp", [False, True])
@pytest.mark.parametrize("e", [0.1, 0.5, 0.86, 0.99])
def test_closed_form_calibration_equals_direct_integration(e, clamp):
    """(H4): the damping from the phase-plane closed form gives, integrated directly from the scaled
    equation of motion (scipy DOP853, rtol 1e-12), the restitution it was made for (to 1e-8)."""
    alpha = damping_coefficient(e, clamp)
    assert restitution_of_damping_ratio(alpha / math.sqrt(5.0), clamp) == pytest.approx(e, rel=1e-12)
    tau, e_direct = scaled_collision(alpha, clamp)
    assert e_direct == pytest.approx(e, rel=1e-8)
    assert tau > ELASTIC_TAU  # damping lengthens the contact


def test_elastic_contact_duration_is_hertz():
    """tau_c(0) integrated equals 2 (5/4)^(2/5) (2/5) B(2/5, 1/2); the coefficient of t_c is 2.87."""
    assert ELASTIC_TAU == pytest.approx(2 * 1.25**0.4 * 0.4 * beta(0.4, 0.5), rel=1e-14)
    assert scaled_collision(0.0, False)[0] == pytest.approx(ELASTIC_TAU, rel=1e-9)
    assert ELASTIC_COEFFICIENT == pytest.approx(2.87, abs=0.005)


def test_kernel_is_hertz_with_tsuji_damping_and_capped_viscous_friction():
    """The kernel against (H2), (H3), (H6) written out independently."""
    law = HertzMindlin.from_units(youngs_modulus="3 MPa", poisson_ratio=0.3, restitution=0.6, friction=0.2,
                                  tangential_damping_ratio=0.8)
    p = law.parameters()
    E, nu = 3e6, 0.3
    e_star = 1 / (2 * (1 - nu**2) / E)  # 1/E* = (1 - nu^2)/E + (1 - nu^2)/E
    g_star = 1 / (2 * 2 * (2 - nu) * (1 + nu) / E)  # 1/G* = 2 (2 - nu)/G, G = E/(2 (1 + nu))
    alpha = math.sqrt(5) * -math.log(0.6) / math.sqrt(math.pi**2 + math.log(0.6) ** 2)
    m, d_eff = 1e-8, 125e-6
    r_star = d_eff / 2
    K = 4 / 3 * e_star * math.sqrt(r_star)
    for delta, ddelta, vt in [(1e-6, 0.3, 1e-4), (2e-5, -0.5, 3.0), (4e-7, 2.0, -1e-3), (3e-5, -20.0, 0.2)]:
        fn, ft = hertz_mindlin_kernel(p, delta, ddelta, vt, m, d_eff)
        fn_expect = K * delta**1.5 + alpha * math.sqrt(m * K) * delta**0.25 * ddelta
        assert fn == pytest.approx(fn_expect, rel=1e-12)
        eta_t = 2 * 0.8 * math.sqrt(m * 8 * g_star * math.sqrt(r_star * delta))
        ft_expect = max(-0.2 * fn, min(0.2 * fn, -eta_t * vt)) if fn > 0 else 0.0
        assert ft == pytest.approx(ft_expect, rel=1e-12, abs=1e-300)
    # the four rows cover: viscous (uncapped) slip, a capped slip, an attractive tail (fn < 0, ft = 0)
    forces = [hertz_mindlin_kernel(p, *row, m, d_eff) for row in [(1e-6, 0.3, 1e-4), (2e-5, -0.5, 3.0),
                                                                   (3e-5, -20.0, 0.2)]]
    assert abs(forces[0][1]) < 0.2 * forces[0][0] and forces[1][1] == pytest.approx(-0.2 * forces[1][0])
    assert forces[2][0] < 0 and forces[2][1] == 0.0
    clamped = HertzMindlin(clamp_attractive=True)
    assert hertz_mindlin_kernel(clamped.parameters(), 3e-5, -20.0, 0.2, m, d_eff) == (0.0, 0.0)


def head_on(v, *contact_overrides, fraction=0.005, d=250e-6):
    """Two equal grains approaching at relative speed v: (duration of the overlap [s], restitution, law)."""
    g = Grains(np.array([0.010, 0.010 + d + 2e-6]), np.full(2, 0.05), np.full(2, d), np.array([v / 2, -v / 2]),
               np.zeros(2), np.zeros(2), np.zeros(2, bool))
    s = scene({}, *VACUUM, f"run.time_step={fraction}", "run.skin=50 um",
              *contact_overrides)
    sim = build_simulation(s, grains=g, observers=[], prepare_flow=False, progress=False)
    law = sim.coupler.contact
    steps = int(1.5 * law.collision_time(mass(d) / 2, d / 2, speed=v) / sim.dt) + int(2e-6 / v / sim.dt) + 5
    t, delta = [0.0], [-2e-6]
    for _ in range(steps):
        sim.advance(1)
        G = sim.G
        t.append(sim.time)
        delta.append(0.5 * (G[loops.D, 0] + G[loops.D, 1]) - abs(G[loops.X, 1] - G[loops.X, 0]))
    t, delta = np.array(t), np.array(delta)
    inside = np.flatnonzero(delta > 0)
    a, b = inside[0], inside[-1]
    assert a > 0 and b < len(t) - 1 and b - a > 100
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (-delta[a - 1]) / (delta[a] - delta[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * delta[b] / (delta[b] - delta[b + 1])
    e = (sim.G[loops.VX, 1] - sim.G[loops.VX, 0]) / v
    assert np.all(np.abs(sim.G[loops.OM, :2]) < 1e-9)  # a head-on impact spins nothing
    return t_out - t_in, e, law


@pytest.mark.parametrize("v", [0.5, 3.0])
def test_elastic_binary_collision_lasts_hertz_time(v):
    """restitution = 1: the overlap lasts 2.868 (m*^2/(R* E*^2 v))^(1/5) to 0.1 % (dt = t_c/220 to t_c/320 of
    a conservative force in position Verlet: second order, measured 1e-5), and energy is kept."""
    duration, e, law = head_on(v, "contact.restitution=1.0")
    d = 250e-6
    m_star, r_star = mass(d) / 2, d / 4
    e_star = 1e6 / (2 * (1 - 0.25**2))
    assert duration == pytest.approx(2.868 * (m_star**2 / (r_star * e_star**2 * v)) ** 0.2, rel=1e-3)
    assert e == pytest.approx(1.0, abs=1e-4)


@pytest.mark.parametrize("v", [0.5, 3.0])
@pytest.mark.parametrize("contact", [(), ("contact.restitution=0.5",),
                                     ("contact.restitution=0.5", "contact.clamp_attractive=true")],
                         ids=["default", "e0.5", "e0.5-clamped"])
def test_binary_collision_gives_the_promised_restitution_and_duration(v, contact):
    """The engine's head-on collision: restitution within 0.5 % of the value asked for at both speeds
    (velocity independence of H4), overlap duration within 0.5 % of (H5). The damping force uses the
    start-of-step velocity (position Verlet), an error first order in dt: measured at most 0.15 %
    (restitution) and 0.15 % (duration) at dt = 0.005 t_c(5 m/s)."""
    duration, e, law = head_on(v, *contact)
    d = 250e-6
    m_star, d_eff = mass(d) / 2, d / 2
    assert e == pytest.approx(law.restitution, rel=5e-3)
    assert duration == pytest.approx(law.collision_time(m_star, d_eff, speed=v), rel=5e-3)
    # within a few percent of Hertz's elastic duration: the damping lengthens it by 1.6 % (e = 0.86),
    # 9 % (e = 0.5) and 10 % (e = 0.5, clamped)
    elastic = ELASTIC_COEFFICIENT * (m_star**2 / (d_eff / 2 * law.moduli()[0] ** 2 * v)) ** 0.2
    assert 1.0 < duration / elastic < {0.86: 1.03, 0.5: 1.12}[law.restitution]


def test_time_step_is_set_and_checked_by_the_hertz_contact():
    law = HertzMindlin()
    d = 250e-6
    m_star = mass(d) / 2
    tc = law.collision_time(m_star, d / 2)
    limit = law.stability_limit(m_star, d / 2)
    assert 0.05 * tc < limit < tc
    with pytest.raises(SceneError) as info:
        head_on(1.0, f"run.time_step={1.01 * limit} s")
    assert str(info.value).startswith('run.time_step = "')
    assert f"stability limit {limit:.3g} s of the smallest grains (d = 250.0 um" in str(info.value)


def test_short_coupled_run_by_registered_name():
    """A settled bed of 40 grains under the wind (Theta = 0.06) with the plugin's contact law, 5 ms."""
    s = scene({"restitution": 0.8}, "grains.count=40", "bed.fixed_count=20", "domain.length=5 mm",
              "bed.placement_height=8 mm", "flow.shields=0.06", "run.duration=5 ms", "run.progress=false",
              "bed.cache=false", "output.snapshot_interval=1 ms", "output.profile_interval=1 ms",
              'output.windows.steady=["2 ms", "end"]', "bed.min_settle_time=0.05 s", "bed.max_settle_time=2 s")
    sim = build_simulation(s)
    law = sim.coupler.contact
    assert isinstance(law, HertzMindlin) and sim.module.contact_kernel is hertz_mindlin_kernel
    assert sim.module.CACHEABLE  # an importable kernel: compiled once, cached on disk like the built-ins
    d_min = float(sim.G[loops.D].min())
    assert sim.t_c == pytest.approx(law.collision_time(mass(d_min) / 2, d_min / 2), rel=1e-12)
    assert sim.dt == pytest.approx(s.tree["run"]["time_step"] * sim.t_c, rel=1e-12)  # the default fraction of t_c
    # the settled bed stands on Hertz contacts: over the run, contacts and floor carry the reduced weight
    # of the mobile grains, so their vertical momentum stays far below the weight's impulse M g' T
    # (without contact forces it would be -M g' T; measured 0.2 % of it)
    nm = sim.nm
    m = sim.G[loops.M, :nm]
    assert np.all(sim.G[loops.VZ, :nm] == 0.0)  # the settled bed starts at rest
    ds = sim.run()
    assert sim.step == sim.total_steps and np.all(np.isfinite(sim.G)) and np.all(np.isfinite(sim.u))
    impulse = float(np.sum(m)) * sim.sp[loops.SP_G] * sim.time
    assert abs(float(np.sum(m * sim.G[loops.VZ, :nm]))) < 0.02 * impulse
    assert np.all(sim.G[loops.Z, :nm] > 0)
    assert ds.attrs["time_step"] == pytest.approx(sim.dt)
    assert load_scene(text=ds.attrs["scene"]).tree["contact"]["law"] == "hertz-mindlin"
