"""Sleeping grains (`[run.sleep]`, engine/sleeping.py): a bed at rest goes to sleep and costs its contacts
nothing, one impact wakes the grains it reaches and no others, the machinery with nobody asleep is the step
without it bit for bit, the sleep state is part of the checkpoint (a resume is bit for bit), and a scene that
cannot sleep is refused naming its key."""

import numpy as np
import pytest

from saltation import build_simulation, load_scene
from saltation.core.errors import SceneError
from saltation.kernels import layout as L

#: the paper scene (its shipped bed) in still air: nothing but gravity and the contacts moves the grains
STILL = ["run.progress=false", "flow.shields=0", "run.duration=1 s"]
#: sleeping grains that fall asleep after 200 quiet steps (the default 1000 would make the test five times longer)
SLEEP = ["run.sleep.enabled=true", "run.sleep.steps=200"]


def _sim(*overrides, prepare_flow=True):
    return build_simulation(load_scene(overrides=list(overrides)), progress=False, observers=[],
                            prepare_flow=prepare_flow)


def _rows(sim):
    return sim.coupler.layout.extra_rows()


@pytest.fixture(scope="module")
def asleep():
    """The shipped bed in still air after 1,500 steps with sleeping grains: the settled bed is at rest."""
    sim = _sim(*STILL, *SLEEP, prepare_flow=False)
    sim.advance(1500)
    return sim


def test_a_bed_at_rest_goes_to_sleep(asleep):
    """Every mobile grain of the settled bed stays within 5 um of where it lay for 200 steps, so all sleep, at
    rest; the fixed row is held (awake 0) from the start."""
    sim = asleep
    aw = sim.G[_rows(sim)["SLEEP_AWAKE"]]
    assert sim.awake_fraction() == 0.0
    assert np.all(aw[sim.nm:] == 0.0)
    assert np.all(sim.G[[L.VX, L.VZ, L.OM], : sim.nm] == 0.0)


def test_one_impact_wakes_the_grains_it_reaches_and_no_others(asleep):
    """A surface grain thrown down into the sleeping bed at 1 m/s wakes the grains it strikes (a listed awake
    neighbour faster than run.sleep.wake_speed = 0.1 m/s), and they the grains they strike; in 300 steps
    (0.5 ms) none of that reaches 5 mm away, where every grain sleeps still, untouched (same position)."""
    sim = _sim(*STILL, *SLEEP, prepare_flow=False)
    sim.restore(asleep.state_arrays())
    G, nm, rows = sim.G, sim.nm, _rows(sim)
    before = G[[L.X, L.Z], :nm].copy()
    lx = sim.params.lx
    top = G[L.Z, :nm] + 0.5 * G[L.D, :nm]
    near_middle = np.abs(G[L.X, :nm] - 0.5 * lx) < 2e-3
    k = int(np.flatnonzero(near_middle)[np.argmax(top[near_middle])])
    G[rows["SLEEP_AWAKE"], k] = 1.0
    G[L.VX, k] = 0.5
    G[L.VZ, k] = -1.0
    sim.advance(300)
    aw = G[rows["SLEEP_AWAKE"], :nm]
    dx = np.abs((G[L.X, :nm] - G[L.X, k] + 0.5 * lx) % lx - 0.5 * lx)
    woke = np.flatnonzero(aw == 1.0)
    assert len(woke) >= 3, f"only {len(woke)} awake: the impact woke nobody"
    assert np.all(dx[woke] < 5e-3), f"grains awake {dx[woke].max() * 1e3:.1f} mm from the impact"
    far = dx > 5e-3
    assert far.sum() > 0.5 * nm and np.all(aw[far] == 0.0)
    assert np.array_equal(G[[L.X, L.Z], :nm][:, far], before[:, far])


def test_with_nobody_asleep_the_step_is_the_step_without_sleeping_bit_for_bit():
    """With sleeping on but a grain needing 10^9 quiet steps to sleep, nobody sleeps, and 1,000 steps of the paper
    scene under the wind (Theta 0.06, its steady start) give the mobile grains and the wind of the step compiled
    without sleeping, bit for bit: the fixed row's drag reaches the wind through row FDX (refreshed where the
    wind changes) as it did through the step's own evaluation, and an awake pair's force times 1.0 is itself."""
    wind = ["run.progress=false", "flow.shields=0.06", "run.duration=1 s"]
    off = _sim(*wind)
    on = _sim(*wind, "run.sleep.enabled=true", "run.sleep.steps=1000000000")
    for sim in (off, on):
        sim.advance(400)
        sim.advance(600)  # two chunks: the refresh at a chunk's start changes nothing
    nm = off.nm
    assert on.awake_fraction() == 1.0
    rows = [L.X, L.Z, L.VX, L.VZ, L.OM]
    assert np.array_equal(on.G[rows, :nm], off.G[rows, :nm])
    assert np.array_equal(on.state.u, off.state.u) and np.array_equal(on.state.l, off.state.l)
    assert np.max(np.abs(off.G[L.VX, :nm])) > 0.0  # the wind moved something


def test_the_sleep_state_is_checkpointed_and_a_resume_is_bit_for_bit(asleep):
    """Under the wind (Theta 0.06, the steady start wind) over the bed that fell asleep in still air, the grains
    whose drag grew by more than run.sleep.wake_force (0.01 here) of their weight wake, some sleep again; a run
    cut in two at a checkpoint (state_arrays, restored into a new Simulation) gives the uncut run's grains,
    sleep rows and wind bit for bit."""
    wind = ["run.progress=false", "flow.shields=0.06", "run.duration=1 s", *SLEEP, "run.sleep.wake_force=0.01"]
    whole = _sim(*wind)
    start = {**asleep.state_arrays(), "u": whole.state.u.copy(), "l": whole.state.l.copy()}
    whole.restore(start)  # the sleeping bed (its list, its step) under the steady wind
    whole.advance(1200)
    part = _sim(*wind, prepare_flow=False)
    part.restore(start)
    part.advance(500)
    saved = part.state_arrays()
    resumed = _sim(*wind, prepare_flow=False)
    resumed.restore(saved)
    resumed.advance(700)
    assert np.array_equal(resumed.G, whole.G) and np.array_equal(resumed.state.u, whole.state.u)
    assert 0.0 < whole.awake_fraction() < 1.0  # the wind woke some and not all


def test_sleeping_without_the_fused_step_is_refused_naming_the_key():
    with pytest.raises(SceneError, match=r"run\.sleep\.enabled"):
        _sim(*STILL, "run.sleep.enabled=true", "run.fuse_passes=false", prepare_flow=False)


def test_the_output_records_the_share_awake():
    """awake_fraction(time) is in the run's output: 1 at the start, below 1 once the still bed sleeps."""
    scene = load_scene(overrides=[*STILL, *SLEEP, "run.duration=2 ms", "output.profile_interval=1 ms"])
    ds = build_simulation(scene, progress=False).run()
    share = ds["awake_fraction"].values
    assert ds["awake_fraction"].attrs["units"] == "1"
    assert share[0] == 1.0 and share[-1] < 0.1


def test_a_bed_settles_without_sleeping_and_the_turbulence_reaches_the_held_grains():
    """A scene with sleeping grains settles its bed without them (the settling composition has no SLEEP rows);
    with the Langevin model, the held grains' drag is evaluated again after each update of the fluctuations (so
    the fluctuations can wake a surface grain: its drag changes by them), in the generated step itself."""
    from saltation.application.bed import settling_coupler, settling_settings
    from saltation.application.compose import coupler_for
    from saltation.kernels import codegen

    scene = load_scene(overrides=["run.sleep.enabled=true", "flow.turbulence.model=langevin"])
    assert coupler_for(scene).sleep and not settling_coupler(scene).sleep
    assert "SLEEP_AWAKE" not in settling_coupler(scene).layout.extra_rows()
    assert settling_settings(scene, 50e-6).sleep is None
    step = codegen.generate_source(coupler_for(scene).composition())[0].split("def run_chunk")[1]
    step = step.split("return nsteps")[0]
    turb = step.index("turbulence_update(")
    assert "held_drag(" in step[turb:], "no refresh of the held grains' drag after the fluctuations' update"


def test_a_grain_the_wind_works_on_stays_awake():
    """Under the wind near the threshold (Theta = 0.02, its steady start) the exposed grains of the surface, whose
    drag is at least run.sleep.drag = 1 % of their weight, never sleep, however still they are, while the bed
    below, where the drag is far smaller, falls asleep: a bed put to sleep whole before it ignites never would."""
    sim = _sim("run.progress=false", "flow.shields=0.02", "run.duration=1 s", *SLEEP)
    sim.advance(1500)
    G, nm, rows = sim.G, sim.nm, _rows(sim)
    aw = G[rows["SLEEP_AWAKE"], :nm]
    exposed = np.abs(G[L.FDX, :nm]) >= 0.01 * G[L.M, :nm] * sim.params.g
    assert exposed.sum() >= 10 and np.all(aw[exposed] == 1.0)
    deep = G[L.Z, :nm] < sim.z_bed - 1e-3
    assert deep.sum() > 500 and aw[deep].mean() < 0.2
