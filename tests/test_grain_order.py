"""The engine's grain order: grains renumbered in cell order at each list build (run.sort_grains), every
output in the user's order; the thread count chosen from the scene's size."""

import numpy as np
import pytest

from saltation.kernels import layout, loops
from saltation.observe.observers import SnapshotRecorder

from conftest import VACUUM, grains, scene, simulation

GRAVITY = ["domain.gravity=9.81 m/s^2", "contact.floor=true"]


def _loose_pack(rng, n=300, Lx=0.025):
    """n grains of 150-350 um on a jittered lattice over the domain (no overlaps), in a shuffled order."""
    d = rng.uniform(150e-6, 350e-6, n)
    cols = int(Lx / 400e-6)
    k = rng.permutation(n)
    x = (k % cols) * (Lx / cols) + 200e-6 + rng.uniform(-20e-6, 20e-6, n)
    z = 200e-6 + (k // cols) * 420e-6 + rng.uniform(-20e-6, 20e-6, n)
    fixed = np.zeros(n, bool)
    return grains(x, z, d, vx=rng.normal(0, 0.05, n), vz=rng.normal(0, 0.05, n), fixed=fixed)


def _cells(G, n, Lx, skin):
    """The cell index of every engine column, computed here as the build defines the cells."""
    d, x, z = G[layout.D, :n], G[layout.X, :n], G[layout.Z, :n]
    cut = d.max() + skin
    ncx = max(1, int(Lx // cut))
    cw = Lx / ncx
    cx = np.clip((x / cw).astype(int), 0, ncx - 1)
    cz = ((z - z.min()) / cut).astype(int)
    return cz * ncx + cx


def test_the_engine_sorts_by_cell_and_keeps_the_users_order_outside(rng):
    g = _loose_pack(rng)
    sim = simulation(g, *GRAVITY)
    ids = sim.user_index()
    assert sorted(ids) == list(range(g.count)) and not np.array_equal(ids, np.arange(g.count))
    cells = _cells(sim.G, sim.n, sim.params.lx, sim.params.skin)
    assert np.all(np.diff(cells[: sim.nm]) >= 0)  # the mobile grains in cell order
    back = sim.grains()  # the user's order: exactly the grains given (nothing has moved yet)
    for name in ("x", "z", "d", "vx", "vz"):
        np.testing.assert_array_equal(getattr(back, name), getattr(g, name))


def test_sorted_and_unsorted_runs_agree_in_the_users_order(rng):
    """The same grains falling onto the floor for 2000 steps, with and without the renumbering: positions and
    velocities in the user's order agree to round-off (1e-9 of a diameter, 1e-6 of the speeds: the two sum
    the contact forces in other orders), so do the snapshots and each grain's Eq. 14 flux."""
    g = _loose_pack(rng)
    runs = []
    for sort in (True, False):
        sim = simulation(g.copy(), *GRAVITY, f"run.sort_grains={str(sort).lower()}", "run.duration=3 ms",
                         "output.sample_interval=1", observers=[SnapshotRecorder(interval=1e-3)])
        ds = sim.run()
        runs.append((sim, ds))
    (a, da), (b, db) = runs
    assert not np.array_equal(a.user_index(), np.arange(a.n)) and np.array_equal(b.user_index(), np.arange(b.n))
    assert a.stats[loops.ST_REBUILDS] > 1
    ga, gb = a.grains(), b.grains()
    np.testing.assert_allclose(ga.x, gb.x, rtol=0, atol=1e-9 * 150e-6)
    np.testing.assert_allclose(ga.z, gb.z, rtol=0, atol=1e-9 * 150e-6)
    vscale = np.abs(gb.vz).max()
    np.testing.assert_allclose(ga.vz, gb.vz, rtol=0, atol=1e-6 * vscale)
    np.testing.assert_allclose(da["grain_z"].values, db["grain_z"].values, rtol=0, atol=1e-9 * 150e-6)
    np.testing.assert_array_equal(da["grain_diameter"].values, g.d)
    fa, fb = da["grain_flux"].values, db["grain_flux"].values
    assert np.nanmax(np.abs(fb)) > 0  # (NaN: a window the run did not reach)
    np.testing.assert_allclose(fa, fb, rtol=0, atol=1e-6 * np.nanmax(np.abs(fb)))


def test_a_small_scene_runs_serially_whatever_threads_asks(rng):
    g = _loose_pack(rng, n=60)
    small = simulation(g.copy(), "run.threads=2")
    assert not small.coupler.parallel and small.metadata["threads"] == 1
    # the same scene told to thread from 0 grains up composes the threaded step (decided without compiling it:
    # the threaded step's own numbers are test_parallel_contacts.py's and, with -m slow, test_fused_step.py's)
    from saltation.application.compose import coupler_for, threads_of

    forced = scene(*VACUUM, "run.threads=2", "run.parallel_min_grains=0")
    assert threads_of(forced, g.x.size) == 2 and coupler_for(forced, threads_of(forced, g.x.size)).parallel


@pytest.mark.parametrize("count, expected", [(9999, 1), (10000, 2)])
def test_the_threshold_of_the_parallel_step(count, expected):
    from saltation import load_scene
    from saltation.application.compose import threads_of

    scene = load_scene(overrides=["run.threads=2", "run.parallel_min_grains=10000"])
    assert threads_of(scene, count) == min(expected, threads_of(scene))
