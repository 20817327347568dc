"""The Verlet list against a brute-force search, and the rebuild criterion.

The list must hold every pair closer than (d_i + d_j)/2 + skin (minimum image
in x) exactly once (serial half list), no fixed-fixed pair and no self pair;
the compiled and the plain-Python build must agree.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba.typed import List

from saltation.kernels import loops, neighbours


def _state(rng, n, nm, Lx, H, dmin, dmax):
    G = np.zeros((loops.NROWS, n))
    G[loops.X] = rng.uniform(0.0, Lx, n)
    G[loops.Z] = rng.uniform(0.0, H, n)
    G[loops.D] = rng.uniform(dmin, dmax, n)
    return G


def _skins(G, n, nm, skin, horizon):
    v = np.hypot(G[loops.VX], G[loops.VZ])
    extra = np.minimum(v * horizon, G[loops.D].max())
    extra[v * horizon < 0.5 * skin] = 0.0
    extra[nm:] = 0.0
    return 0.5 * skin + extra


def _brute(G, n, nm, Lx, skin, horizon=0.0):
    x, z, d = G[loops.X], G[loops.Z], G[loops.D]
    s = _skins(G, n, nm, skin, horizon)
    out = set()
    for i in range(n):
        for j in range(i + 1, n):
            if i >= nm and j >= nm:
                continue
            dx = x[i] - x[j]
            dx -= Lx * np.round(dx / Lx)
            rc = 0.5 * (d[i] + d[j]) + s[i] + s[j]
            if dx * dx + (z[i] - z[j]) ** 2 < rc * rc:
                out.add((i, j))
    return out


def _listed(into, G, n, nm, Lx, skin, horizon=0.0):
    start = np.zeros(n + 1, np.int64)
    nbr = np.empty(8, np.int64)  # deliberately too small: the build reports the size it needs
    k = into(G, n, nm, Lx, skin, start, nbr, horizon)
    if k > nbr.size:
        nbr = np.empty(k, np.int64)
        assert into(G, n, nm, Lx, skin, start, nbr, horizon) == k
    assert np.allclose(G[loops.SKN], _skins(G, n, nm, skin, horizon), rtol=1e-14, atol=0)
    pairs = []
    for i in range(n):
        for m in range(start[i], start[i + 1]):
            pairs.append((min(i, nbr[m]), max(i, nbr[m])))
    assert start[n] == len(pairs) == k
    return pairs


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**31), n=st.integers(2, 160), frac_fixed=st.floats(0, 0.5),
       narrow=st.booleans(), skin=st.floats(1e-6, 3e-4), moving=st.floats(0, 1), horizon=st.sampled_from([0, 1e-4]))
def test_list_is_the_brute_force_pair_set(seed, n, frac_fixed, narrow, skin, moving, horizon):
    """Also with per-grain skins: a fraction ``moving`` of the grains at up to 10 m/s, and ``horizon``
    seconds of their travel added to their skins (up to the largest diameter)."""
    rng = np.random.default_rng(seed)
    nm = n - int(frac_fixed * n)
    Lx = 1.5e-3 if narrow else 6e-3  # narrow: fewer than 3 cell columns, the single-column path
    G = _state(rng, n, nm, Lx, 4e-3, 5e-5, 7e-4)
    fast = rng.uniform(size=n) < moving
    G[loops.VX] = np.where(fast, rng.uniform(-10, 10, n), 0.0)
    G[loops.VZ] = np.where(fast, rng.uniform(-3, 3, n), 0.0)
    expect = _brute(G, n, nm, Lx, skin, horizon)
    for build in (neighbours._build_into, neighbours._build_into.py_func):  # compiled and plain Python
        pairs = _listed(build, G.copy(), n, nm, Lx, skin, horizon)
        assert len(pairs) == len(set(pairs)), "a pair listed twice"
        assert all(i != j for i, j in pairs)
        assert set(pairs) == expect


def test_rebuild_when_the_two_largest_displacements_exceed_the_skin():
    n = nm = 5
    G = np.zeros((loops.NROWS, n))
    G[loops.D] = 2e-4
    G[loops.X] = G[loops.XREF] = np.linspace(1e-3, 5e-3, n)
    skin = 1e-4
    G[loops.SKN] = 0.5 * skin
    stats = np.zeros(loops.NSTATS, np.int64)
    check = loops.needs_rebuild
    # one grain moved 0.9 skin, the others nothing: no pair can have closed the gap
    G[loops.X, 2] += 0.9 * skin
    assert not check(G, nm, 1e-2, 0.5 * skin, 1e9, stats)
    # a second grain moved 0.2 skin: 0.9 + 0.2 > 1, the two could have met
    G[loops.Z, 4] += 0.2 * skin
    assert check(G, nm, 1e-2, 0.5 * skin, 1e9, stats)
    # displacement across the periodic edge counts as the short way round
    G[loops.Z, 4] = G[loops.ZREF, 4]
    G[loops.X, 2] = G[loops.XREF, 2] + 0.5 * skin
    G[loops.XREF, 0] = 1e-2 - 1e-5
    G[loops.X, 0] = 2e-5  # moved 0.3 skin across x = Lx: 0.5 + 0.3 < 1
    assert not check(G, nm, 1e-2, 0.5 * skin, 1e9, stats)
    G[loops.X, 0] = 6e-5  # 0.7 skin the short way round: 0.5 + 0.7 > 1
    assert check(G, nm, 1e-2, 0.5 * skin, 1e9, stats)
    assert stats[loops.ST_STATUS] == loops.OK


def test_a_grain_with_a_wider_skin_may_travel_farther():
    """Grain 2 was given a skin of 3 skin/2 at the build (it was moving): it may travel up to 2 skin before a
    rebuild when the others rest, and its excess over its own skin counts against the others' travel."""
    n = nm = 5
    G = np.zeros((loops.NROWS, n))
    G[loops.D] = 2e-4
    G[loops.X] = G[loops.XREF] = np.linspace(1e-3, 5e-3, n)
    skin = 1e-4
    G[loops.SKN] = 0.5 * skin
    G[loops.SKN, 2] = 1.5 * skin
    stats = np.zeros(loops.NSTATS, np.int64)
    G[loops.X, 2] += 1.9 * skin  # excess 0.4 skin; a resting grain has -0.5 skin
    assert not loops.needs_rebuild(G, nm, 1e-2, 0.5 * skin, 1e9, stats)
    G[loops.X, 2] += 0.2 * skin  # excess 0.6 skin > 0.5 skin
    assert loops.needs_rebuild(G, nm, 1e-2, 0.5 * skin, 1e9, stats)
    G[loops.X, 2] -= 0.2 * skin
    G[loops.Z, 0] += 0.15 * skin  # excess -0.35 skin: 0.4 - 0.35 > 0
    assert loops.needs_rebuild(G, nm, 1e-2, 0.5 * skin, 1e9, stats)


@pytest.mark.parametrize("seed", range(6))
def test_the_parallel_list_check_decides_as_the_serial_one(seed):
    """The parallel step's list check (fixed chunks of grains, merged in order) gives the serial check's verdict and
    reports the same first unhealthy grain, on 10,000 grains whose two largest excesses straddle the rebuild
    criterion and may sit in any chunk."""
    from saltation import load_scene
    from saltation.application.compose import coupler_for

    par = coupler_for(load_scene(overrides=["run.threads=2"]), threads=2).build()
    assert par.PARALLEL and par.CHECK_CHUNK < 10_000
    rng = np.random.default_rng(seed)
    n = nm = 10_000
    skin = 1e-4
    for trial in range(20):
        G = np.zeros((loops.NROWS, n))
        G[loops.X] = G[loops.XREF] = rng.uniform(0, 0.4, n)
        G[loops.Z] = G[loops.ZREF] = rng.uniform(0, 0.01, n)
        G[loops.SKN] = 0.5 * skin
        G[loops.X] += rng.uniform(-0.3, 0.3, n) * skin
        a, b = rng.choice(n, 2, replace=False)
        G[loops.X, a] += rng.uniform(0.3, 0.7) * skin
        G[loops.Z, b] += rng.uniform(0.3, 0.7) * skin
        if trial % 5 == 4:  # an unhealthy grain (or two): the first is reported
            bad = np.sort(rng.choice(n, 2, replace=False))
            G[loops.VX, bad[0]] = 1e3
            G[loops.VZ, bad[1]] = np.nan
        s1 = np.zeros(loops.NSTATS, np.int64)
        s2 = np.zeros(loops.NSTATS, np.int64)
        serial = loops.needs_rebuild(G, nm, 0.4, 0.5 * skin, 50.0, s1)
        assert par.needs_rebuild(G, nm, 0.4, 0.5 * skin, 50.0, s2) == serial
        np.testing.assert_array_equal(s1, s2)
