"""A wind that changes in time (`[flow.schedule]`): from each listed time on, the shear stress rho_f u_*^2 of the
Shields number at the same place is applied at the top of the flow; before the first, flow.shields. The change
is the same as setting the new shear velocity by hand at that step (bit for bit), it enters the column's
momentum budget as rho_f (u_new^2 - u_old^2) per unit area and time, a resumed run takes the schedule up where it
was, and a bad schedule is refused naming its key."""

import math

import numpy as np
import pytest

from saltation.core.errors import SceneError
from saltation.kernels import loops
from saltation.laws.shields import shear_velocity

from conftest import grains, scene, simulation

#: the paper scene's composition (flow, drag, floor, rotation) over one resting grain, a short published start
BASE = ["run.progress=false", "bed.cache=false", "flow.shields=0.04", "flow.initial.mode=published",
        "flow.initial.spinup_steps=10", "run.time_step=10 us", "flow.update_interval=10"]
CHANGE_STEP, TOTAL = 200, 400  # both multiples of flow.update_interval


def one_grain():
    return grains([0.01], [125e-6], [250e-6])


def run(*overrides, duration_steps=TOTAL):
    sim = simulation(one_grain(), *overrides, f"run.duration={duration_steps * 10} us", base=BASE,
                     prepare_flow=True, observers=[])
    sim.run()
    return sim


def u_of(theta):
    return shear_velocity(theta, 2700.0, 1.225, 9.81, 250e-6)


def test_the_schedule_is_the_shear_velocity_set_by_hand_at_its_step():
    sched = [("flow.schedule.times", [f"{CHANGE_STEP * 10} us"]), ("flow.schedule.shields", [0.02])]
    a = simulation(one_grain(), *sched, f"run.duration={TOTAL * 10} us", base=BASE, prepare_flow=True, observers=[])
    assert a.schedule == ((CHANGE_STEP, pytest.approx(u_of(0.02), rel=1e-12)),)
    a.run()
    assert a.u_star == pytest.approx(u_of(0.02), rel=1e-12) and a.sp[loops.SP_USTAR] == a.u_star
    assert a.fp[2] == a.u_star  # the flow kernel's top stress (laws/flow.py: p = (rho_f, nu, u_star, dz, ...))
    b = simulation(one_grain(), f"run.duration={CHANGE_STEP * 10} us", base=BASE, prepare_flow=True, observers=[])
    b.run()
    b.set_shear_velocity(u_of(0.02))
    b.run(duration=TOTAL * 10e-6)
    assert a.step == b.step == TOTAL
    assert np.array_equal(a.G, b.G) and np.array_equal(a.state.u, b.state.u) and np.array_equal(a.state.l, b.state.l)


def test_the_change_enters_the_momentum_budget_as_the_difference_of_the_top_stresses():
    """From the same state, the column with the lowered top stress loses momentum through its top at
    rho_f (u_old^2 - u_new^2) per unit area faster than the one without. In 2 ms the change diffuses about
    sqrt(nu_t t) ~ 7 mm down from the top (nu_t ~ kappa u_* z ~ 0.02 m^2/s), so the upper half of the 20 cm
    column holds nearly all of it: sum over z > 10 cm of (u_A - u_C) dz = t (u_new^2 - u_old^2), to 1e-3. The
    rest: Eq. 13's wall value follows the u_* of the schedule, which shifts the whole marched l by about 1e-6 m
    (against l ~ 4 cm at 10 cm), and so the stress across 10 cm by a few 1e-4 of the change (2.7e-4 measured);
    a change that did not reach the top boundary would miss by 100 %."""
    sched = [("flow.schedule.times", [f"{CHANGE_STEP * 10} us"]), ("flow.schedule.shields", [0.02])]
    a = run(*sched)
    c = run()
    assert not np.array_equal(a.state.u, c.state.u)
    t = (TOTAL - CHANGE_STEP) * 10e-6
    expected = t * (u_of(0.02) ** 2 - u_of(0.04) ** 2)
    upper = np.arange(a.nz + 1) * a.dz > 0.1
    measured = np.sum(a.state.u[upper] - c.state.u[upper]) * a.dz
    assert measured == pytest.approx(expected, rel=1e-3)


def test_a_resumed_run_takes_up_the_schedule_where_it_was():
    sched = [("flow.schedule.times", [f"{CHANGE_STEP * 10} us", f"{(CHANGE_STEP + 100) * 10} us"]),
             ("flow.schedule.shields", [0.02, 0.03])]
    whole = run(*sched)
    part = simulation(one_grain(), *sched, f"run.duration={(CHANGE_STEP + 50) * 10} us", base=BASE,
                      prepare_flow=True, observers=[])
    part.run()
    saved = part.state_arrays()
    resumed = simulation(one_grain(), *sched, f"run.duration={TOTAL * 10} us", base=BASE, prepare_flow=True,
                         observers=[])
    resumed.restore(saved)
    assert resumed.u_star == pytest.approx(u_of(0.04), rel=1e-12)  # before run(): the scene's start value
    resumed.run()
    assert resumed.u_star == pytest.approx(u_of(0.03), rel=1e-12)
    assert np.array_equal(resumed.state.u, whole.state.u) and np.array_equal(resumed.G, whole.G)


@pytest.mark.parametrize("times, shields_, key", [
    (["1 s", "2 s"], [0.03], "flow.schedule.shields"),
    (["2 s", "1 s"], [0.03, 0.02], r"flow.schedule.times\[1\]"),
    (["0 s"], [0.03], r"flow.schedule.times\[0\]"),
    (["1 m"], [0.03], r"flow.schedule.times\[0\]"),
    (["1 s"], [-0.01], r"flow.schedule.shields\[0\]"),
    (["1 s"], [math.nan], r"flow.schedule.shields\[0\]"),
])
def test_a_bad_schedule_is_refused_naming_its_key(times, shields_, key):
    with pytest.raises(SceneError, match=key):
        scene(("flow.schedule.times", times), ("flow.schedule.shields", shields_))


def test_no_schedule_is_no_change():
    sc = scene()
    assert sc.si["flow.schedule"] == ()
