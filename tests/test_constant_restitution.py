"""contact.law = "constant-restitution" (laws/contact.py: ConstantRestitution): one normal restitution for every
pair. Table 1's constant nu_n gives a restitution that falls with the pair's mass (0.42 for two 80 um grains
against 0.86 for two 250 um grains); this law gives every head-on pair the same e_n, its damping following
from the pair's reduced mass. Measured in vacuum (no gravity, drag or floor) at the default time step."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saltation.kernels import loops
from saltation.laws.contact import ConstantRestitution, LinearSpringDashpot, damping_ratio

from conftest import grains, scene, simulation

RHO_P = 2700.0  # Table 1 (the paper scene's grains.density)


def m_eff(d):
    return 0.5 * RHO_P * math.pi / 6.0 * d**3


def head_on(d, *overrides, v=1.0):
    """The measured normal restitution of two equal grains of diameter ``d`` [m] meeting head-on at
    relative speed ``v`` [m/s], at the scene's time step (the default: t_c/10 of this pair), friction off."""
    g = grains([0.010, 0.010 + d + 1e-7], [0.05, 0.05], [d, d], vx=[v / 2, -v / 2])
    sim = simulation(g, "contact.friction=inf", "contact.floor=true", *overrides)
    tc = sim.coupler.contact.collision_time(m_eff(d), d / 4)
    sim.advance(int(math.ceil(4.0 * tc / sim.dt)) + 10)  # the approach, the contact and a margin apart
    assert sim.G[loops.X, 1] - sim.G[loops.X, 0] > d  # apart again
    return (sim.G[loops.VX, 1] - sim.G[loops.VX, 0]) / v, sim


@settings(max_examples=60, deadline=None)
@given(e=st.floats(0.01, 1.0))
def test_the_damping_ratio_gives_back_the_restitution_in_closed_form(e):
    """zeta(e) inverts e = exp(-pi zeta / sqrt(1 - zeta^2)) (the damped oscillator's closed form)."""
    z = damping_ratio(e)
    assert 0.0 <= z < 1.0
    assert math.exp(-math.pi * z / math.sqrt(1.0 - z * z)) == pytest.approx(e, rel=1e-12)


def test_the_default_is_table_1s_250_um_pair():
    """restitution = 0.86: Table 1's law at two 250 um grains (0.859), to the two digits the default keeps."""
    assert LinearSpringDashpot().restitution(m_eff(250e-6)) == pytest.approx(0.86, abs=0.005)
    law = ConstantRestitution()
    assert law.restitution == 0.86 and law.stiffness == LinearSpringDashpot().stiffness
    assert law.tangential_damping == LinearSpringDashpot().tangential_damping and law.friction == 0.5
    # the pair's damping is the Table 1 value exactly where the restitutions agree
    e250 = LinearSpringDashpot().restitution(m_eff(250e-6))
    assert ConstantRestitution(restitution=e250).normal_damping(m_eff(250e-6)) == pytest.approx(2.1e-5, rel=1e-9)


@pytest.mark.parametrize("d", [80e-6, 250e-6, 500e-6])
def test_every_size_rebounds_with_the_one_restitution_at_the_default_time_step(d):
    """The issue's criterion: an 80 um and a 500 um pair both rebound with 0.86 within 2 % at the default step
    (t_c/10). The measured e_n differs from the closed form by the scheme's error at w dt = pi/10, which is
    the same for every size (zeta and w dt are): the sizes agree with each other within 1e-3, the part left to
    where the first touch falls within a step (the same gap closes in a different fraction of each size's
    step), while Table 1's law spans 0.37 to 0.96."""
    e, sim = head_on(d, "contact.law=constant-restitution")
    assert sim.dt == pytest.approx(0.1 * sim.coupler.contact.collision_time(m_eff(d), d / 4), rel=1e-12)
    assert e == pytest.approx(0.86, rel=0.02)
    e_ref, _ = head_on(250e-6, "contact.law=constant-restitution")
    assert e == pytest.approx(e_ref, rel=1e-3)


def test_table_1s_law_measured_the_same_way_spans_the_sizes():
    """The contrast, measured with the same helper: Table 1's 80 um pair at t_c/10 rebounds with about 0.37
    (0.42 in closed form; the scheme's error is largest where the damping is), its 500 um pair with 0.95."""
    e80, _ = head_on(80e-6)
    e500, _ = head_on(500e-6)
    assert 0.33 < e80 < 0.45 and e500 == pytest.approx(LinearSpringDashpot().restitution(m_eff(500e-6)), rel=0.01)


def test_a_finer_step_converges_to_the_set_restitution():
    """At t_c/100 the measured e_n is the set one within 0.3 % (the scheme's error, O(w dt), shrinks tenfold)."""
    e, _ = head_on(80e-6, "contact.law=constant-restitution", "contact.restitution=0.7", "run.time_step=0.01")
    assert e == pytest.approx(0.7, rel=3e-3)


def test_the_law_is_a_scene_choice_with_checked_parameters():
    sc = scene("contact.law=constant-restitution", "contact.restitution=0.9")
    law = sc.laws["contact"]
    assert isinstance(law, ConstantRestitution) and law.restitution == 0.9
    assert np.array_equal(law.parameters()[[0, 2]], [4.3, 4.4e-8])
    from saltation.core.errors import SceneError

    with pytest.raises(SceneError, match="contact.restitution"):
        scene("contact.law=constant-restitution", "contact.restitution=1.5")
    with pytest.raises(SceneError, match="contact.normal_damping"):
        scene("contact.law=constant-restitution", "contact.normal_damping=1e-5 kg/s")
