"""The parallel step's contact loop against the serial one, on the same half list.

The parallel step cuts the owners of the half list into ranges (one per thread), of nearly equal pair counts;
each range sums both sides of its pairs into a buffer of its own, and the buffers are added to the grains'
forces in range order. It must give the serial forces to round-off (the sums are reordered, nothing else),
the same forces bit for bit on every call with the same ranges, at any thread count, the same count of deep overlaps and the same
first deepest pair as the serial loop, which walks the list in the same order.
"""

import numba
import numpy as np
import pytest
from numba.typed import List

from conftest import simulation, grains
from saltation.kernels import loops


def _dense(rng, n, nm):
    """n grains at random positions in a strip, overfilled so that most of them overlap a neighbour (some deeply), with random velocities and spins."""
    d = rng.uniform(150e-6, 450e-6, n)
    Lx = 0.01
    area = np.sum(np.pi * d**2 / 4) / 0.95  # overfilled: most grains touch
    H = area / Lx
    G = np.zeros((loops.NROWS, n))
    G[loops.X] = rng.uniform(0, Lx, n)
    G[loops.Z] = rng.uniform(0, H, n)
    G[loops.D] = d
    G[loops.VX] = rng.normal(0, 0.3, n)
    G[loops.VZ] = rng.normal(0, 0.3, n)
    G[loops.OM] = rng.normal(0, 300, n)
    m = 2650 * np.pi * d**3 / 6
    G[loops.M] = m
    G[loops.INV_M] = 1 / m
    G[loops.INV_M, nm:] = 0.0
    return G, Lx


@pytest.fixture(scope="module")
def both():
    """The contact parameters of the paper's law and the parallel module (the serial one is ``loops``)."""
    from saltation import load_scene
    from saltation.application.compose import coupler_for

    sim = simulation(grains(np.array([0.001]), np.array([0.002]), np.array([2e-4])))
    par = coupler_for(load_scene(overrides=["run.threads=2"]), threads=2).build()
    assert par.PARALLEL and not loops.PARALLEL
    return sim.cp, par


@pytest.mark.parametrize("seed", range(4))
def test_the_ranges_give_the_serial_forces(both, seed):
    cp, par = both
    rng = np.random.default_rng(seed)
    n, nm = 700, 640
    G, Lx = _dense(rng, n, nm)
    start = np.zeros(n + 1, np.int64)
    nbl = List([np.empty(8 * n, np.int64)])
    stats = np.zeros(loops.NSTATS, np.int64)
    loops.build_neighbours(G, n, nm, Lx, 1e-4, start, nbl, stats, 0.0, True)
    assert start[n] > 2 * n  # a dense list: every range has work
    ref = G.copy()
    s_ref = np.zeros(loops.NSTATS, np.int64)
    loops.contact_forces(ref, n, start, nbl[0], Lx, cp, 0.02, G[loops.D].min(), s_ref, False)
    assert s_ref[loops.ST_DEEP] > 0  # the 2 % limit is passed by some pairs: the report is exercised
    previous = numba.get_num_threads()
    try:
        for threads in range(1, numba.config.NUMBA_NUM_THREADS + 1):
            numba.set_num_threads(threads)
            for ranges in (1, 2, 3, 8):  # ranges per thread count are the engine's choice; any count is correct
                runs = []
                for _ in range(2):
                    H = G.copy()
                    s = np.zeros(loops.NSTATS, np.int64)
                    par.contact_forces(H, n, start, nbl[0], Lx, cp, 0.02, G[loops.D].min(), s, False, ranges)
                    runs.append((H, s))
                (a, sa), (b, sb) = runs
                np.testing.assert_array_equal(a, b)  # the same ranges: the same numbers
                np.testing.assert_array_equal(sa, sb)
                for row in (loops.FX, loops.FZ, loops.TQ):
                    scale = np.abs(ref[row]).max()
                    assert scale > 0
                    np.testing.assert_allclose(a[row], ref[row], rtol=0, atol=1e-13 * scale)
                for key in (loops.ST_DEEP, loops.ST_DEEPMAX, loops.ST_GRAIN, loops.ST_OTHER):
                    assert sa[key] == s_ref[key]
                # each pair once and opposite on its two grains: the contact forces sum to zero (round-off)
                for row in (loops.FX, loops.FZ):
                    assert abs(a[row].sum()) < 1e-12 * np.abs(a[row]).sum()
    finally:
        numba.set_num_threads(previous)


@pytest.mark.slow  # compiles the threaded step (~45 s); the ranges' forces are checked above without it
def test_the_parallel_step_takes_its_ranges_from_the_thread_count():
    """The engine cuts the contact loop into as many ranges as the step has threads (one when serial)."""
    n = 12_000  # above run.parallel_min_grains: the parallel step; a lattice of grains apart, 1.2 d
    per_row = 200
    k = np.arange(n)
    g = grains((k % per_row) * 1.2e-4 + 6e-5, 0.05 + (k // per_row) * 1.2e-4, np.full(n, 1e-4))
    # with the floor on: the compositions of test_engine's parallel and serial scenes (no extra compile)
    par = simulation(g, "run.threads=2", "contact.floor=true")
    ser = simulation(g, "run.threads=1", "contact.floor=true")
    assert par.coupler.parallel and not ser.coupler.parallel
    assert par.sp[loops.SP_RANGES] == numba.get_num_threads() == par.metadata["threads"]
    assert ser.sp[loops.SP_RANGES] == 1
