"""Eq. 14-15 from the accumulators (observe/fluxes.py), against computations written here.

Eq. 15 (docs/physics.md, Sec. 19; the docstring of ``d50_transport``): sort the grains by diameter, smallest
first; d50,t is the diameter of the first grain at which the cumulative flux reaches (>=) half the total; NaN
when the total is not positive. For fluxes that are not negative this is the *lower* flux-weighted median:
sorted from the largest grain down, the same rule gives the upper one, and the two differ only where a partial
sum is exactly half the total. So the cases below that tell the sort direction put a partial sum exactly on
the half (fluxes that are small integers, whose sums are exact in floating point).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saltation.observe.fluxes import d50_transport, d50_transport_columns, flux_outputs


def flux_median(d, q):
    """Eq. 15 written out: ascending diameters, the first whose running sum of flux reaches half the total.

    The running sum is added one grain at a time, as the text says; the total is the sum of all fluxes in the
    same order, so that where every sum is exact (integer fluxes) nothing depends on how it is rounded."""
    pairs = sorted(zip((float(v) for v in d), (float(v) for v in q)), key=lambda p: p[0])
    total = 0.0
    for _, qi in pairs:
        total += qi
    if not total > 0:
        return math.nan
    running = 0.0
    for di, qi in pairs:
        running += qi
        if running >= 0.5 * total:
            return di
    raise AssertionError("unreachable: the running sum ends at the total")


UM = 1e-6


@pytest.mark.parametrize("d,q,expected", [
    # two grains of equal flux: the running sum reaches half at the first, the smaller (descending: the larger)
    ([100 * UM, 200 * UM], [1.0, 1.0], 100 * UM),
    # the same given largest first: the sort is on the diameters, not on the order of the arrays
    ([200 * UM, 100 * UM], [1.0, 1.0], 100 * UM),
    # all the flux in the two extreme grains, none between: lower median the smallest, upper the largest
    ([90 * UM, 150 * UM, 260 * UM, 410 * UM], [0.5, 0.0, 0.0, 0.5], 90 * UM),
    # four equal fluxes, shuffled: half is reached at the second smallest (descending: the second largest)
    ([300 * UM, 120 * UM, 480 * UM, 200 * UM], [2.0, 2.0, 2.0, 2.0], 200 * UM),
    # skewed: the fine grains carry little each but many; half is reached at 180 um
    ([100 * UM, 140 * UM, 180 * UM, 250 * UM, 400 * UM], [1.0, 1.0, 2.0, 3.0, 1.0], 180 * UM),
    # one grain carries more than half: it is the answer, whatever the others (not the largest, not the smallest)
    ([100 * UM, 200 * UM, 300 * UM, 400 * UM, 500 * UM], [0.1, 0.1, 3.0, 0.1, 0.1], 300 * UM),
    # grains of zero flux below the median do not move it
    ([50 * UM, 60 * UM, 250 * UM, 260 * UM], [0.0, 0.0, 1.0, 3.0], 260 * UM),
    # a single grain
    ([220 * UM], [4.0], 220 * UM),
], ids=["two-equal", "two-equal-largest-first", "extremes-only", "four-equal-shuffled", "skewed-to-fine",
        "one-dominates", "zero-flux-fines", "single"])
def test_d50_transport_is_the_lower_flux_weighted_median_of_ascending_diameters(d, q, expected):
    assert flux_median(d, q) == expected  # the computation written here agrees with the hand-worked answer
    assert d50_transport(np.array(d), np.array(q)) == expected


def test_d50_transport_without_transport_is_nan():
    d = np.array([100 * UM, 200 * UM])
    for q in ([0.0, 0.0], [1.0, -1.0], [-1.0, -2.0]):
        assert math.isnan(d50_transport(d, np.array(q)))
    assert math.isnan(d50_transport(np.array([]), np.array([])))


diameters = st.floats(50 * UM, 600 * UM)


@st.composite
def integer_fluxes(draw):
    """Diameters (with ties among them) and fluxes that are small integers, times a power of two: every sum
    is exact, and partial sums land exactly on half the total often."""
    n = draw(st.integers(1, 12))
    pool = draw(st.lists(diameters, min_size=1, max_size=n))
    d = [draw(st.sampled_from(pool)) for _ in range(n)]
    q = [float(draw(st.integers(0, 4))) for _ in range(n)]
    scale = 2.0 ** draw(st.integers(-60, 10))
    return np.array(d), np.array(q) * scale


@settings(max_examples=300, deadline=None)
@given(integer_fluxes())
def test_d50_transport_equals_eq15_written_out(case):
    d, q = case
    got = d50_transport(d, q)
    want = flux_median(d, q)
    if math.isnan(want):
        assert math.isnan(got)
    else:
        assert got == want


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(diameters, st.floats(0.0, 1.0, allow_subnormal=False)), min_size=1, max_size=40), st.randoms())
def test_d50_transport_splits_the_flux_in_half(grains, random):
    """Any non-negative fluxes: d50,t is a diameter of the sample, the grains below it carry less than half of
    the flux and those up to it at least half, and it does not depend on the order of the grains.

    Tolerance: the code's total and running sums are rounded differently from the ones here (numpy sums
    pairwise), by at most n eps of the total, n <= 40; 1e-12 of the total covers that a hundred times. No
    subnormal fluxes: half of 5e-324 is 0, and no flux is that small."""
    d = np.array([g[0] for g in grains])
    q = np.array([g[1] for g in grains])
    total = q.sum()
    got = d50_transport(d, q)
    if not total > 0:
        assert math.isnan(got)
        return
    assert got in d
    slack = 1e-12 * total
    assert q[d < got].sum() < 0.5 * total + slack
    assert q[d <= got].sum() >= 0.5 * total - slack
    perm = list(range(len(d)))
    random.shuffle(perm)
    assert d50_transport(d[perm], q[perm]) == got or abs(q[d < got].sum() - 0.5 * total) <= slack


def test_d50_transport_with_upwind_grains_is_the_first_crossing():
    """Eq. 14 counts grains moving upwind with negative flux. With q = 1, -1, 0.2, 0.9 (ascending d) the
    running sum is 1, 0, 0.2, 1.1 and half the total is 0.55: the first grain reaches it."""
    d = np.array([100 * UM, 200 * UM, 300 * UM, 400 * UM])
    q = np.array([1.0, -1.0, 0.2, 0.9])
    assert flux_median(d, q) == 100 * UM
    assert d50_transport(d, q) == 100 * UM


def test_flux_outputs_divide_by_the_sampled_window_length():
    """Two grains, three slabs, two windows (the second never sampled): Q_i = Qg / T, Q = sum Q_i, q(z) sums the
    grains' slab fluxes, d50,t per window and per slab is Eq. 15 on those, and an empty window is NaN."""
    d = np.array([100 * UM, 300 * UM])
    Qz = np.zeros((2, 2, 3))
    Qz[0, 0] = [3.0, 1.0, 0.0]  # grain 0 (fine): mostly in the lowest slab
    Qz[0, 1] = [1.0, 3.0, 0.0]  # grain 1 (coarse): mostly in the middle one
    Qg = Qz.sum(axis=2) * 0.5  # per unit height times slab height 0.5: the grains' fluxes
    T = np.array([4.0, 0.0])
    out = flux_outputs(Qg, Qz, d, T)
    np.testing.assert_array_equal(out["window_length"], T)
    np.testing.assert_array_equal(out["grain_flux"][0], [0.5, 0.5])  # (4 * 0.5) / 4 each
    assert out["total_flux"][0] == 1.0
    np.testing.assert_array_equal(out["flux_profile"][0], [1.0, 1.0, 0.0])
    assert out["d50_transport"][0] == 100 * UM  # equal fluxes: the lower median
    assert out["d50_transport_profile"][0, 0] == 100 * UM  # the fine grain carries 3/4 of the lowest slab
    assert out["d50_transport_profile"][0, 1] == 300 * UM  # the coarse one 3/4 of the middle one
    assert math.isnan(out["d50_transport_profile"][0, 2])  # no flux there
    for name in ("grain_flux", "total_flux", "flux_profile", "d50_transport", "d50_transport_profile"):
        assert np.all(np.isnan(out[name][1])), name  # the window that was never sampled


def test_flux_outputs_of_a_window_shorter_than_a_second():
    """Eq. 14 divides by the sampled length T whatever it is: a window of 0.5 s (a short run's steady window)
    doubles the accumulated flux, it is not taken for an empty one."""
    d = np.array([100 * UM, 300 * UM])
    Qz = np.zeros((1, 2, 2))
    Qz[0, :, 0] = [1.0, 3.0]
    out = flux_outputs(Qz.sum(axis=2), Qz, d, np.array([0.5]))
    np.testing.assert_array_equal(out["grain_flux"][0], [2.0, 6.0])
    assert out["total_flux"][0] == 8.0
    assert out["d50_transport"][0] == 300 * UM


def _d50_one_column(d, q):
    """Eq. 15 of one column with numpy's own sums, one column at a time (the scalar form the vectorised one
    replaced, kept here as the reference): numpy's pairwise total, the running sum down the stably sorted
    diameters, the first crossing of half the total (the last grain where it is reached only by rounding)."""
    total = q.sum()
    if not total > 0:
        return math.nan
    order = np.argsort(d, kind="stable")
    c = np.cumsum(q[order])
    k = int(np.argmax(c >= 0.5 * total)) if c[-1] >= 0.5 * total else d.size - 1
    return float(d[order][k])


def _profile_column_by_column(d, q):
    """The d50,t profile as Eq. 15 reads it, one height at a time with :func:`_d50_one_column` (the reference)."""
    out = np.full(q.shape[1], np.nan)
    for j in range(q.shape[1]):
        if np.any(q[:, j] != 0):
            out[j] = _d50_one_column(d, np.ascontiguousarray(q[:, j]))
    return out


@pytest.mark.parametrize("grains", [1, 2, 3, 7, 8, 9, 16, 17, 127, 128, 129, 600])
def test_the_profile_at_all_heights_at_once_is_eq15_height_by_height_bit_for_bit(grains):
    """d50_transport_columns against the scalar Eq. 15 column by column, bit for bit: fluxes of both signs (grains
    moving upwind), all-zero columns, columns whose total is negative, tied diameters, the sizes where numpy's
    pairwise sums change their blocks (8, 128), and columns whose running sum crosses half only at the end."""
    rng = np.random.default_rng(grains)
    heights = 40
    d = rng.choice(np.array([80, 120, 250, 250, 400, 600]) * UM, grains)
    q = rng.standard_normal((grains, heights)) * (rng.random((grains, heights)) < 0.4)
    q[:, 0] = 0.0  # no flux at this height
    q[:, 1] = -np.abs(q[:, 1])  # only upwind: total not positive
    q[:, 2] = np.abs(q[:, 2])  # only downwind
    q[:, 3] = 0.0
    q[-1, 3] = 1.0  # one grain carries it all
    got = d50_transport_columns(d, q)
    ref = _profile_column_by_column(d, q)
    np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
    assert np.array_equal(got[~np.isnan(ref)].view(np.uint64), ref[~np.isnan(ref)].view(np.uint64))
    assert np.isnan(got[0]) and np.isnan(got[1])


def test_flux_outputs_profile_is_eq15_height_by_height_on_a_transport_like_accumulator():
    """The whole of flux_outputs' d50 profile against the reference on an accumulator shaped as a run's (windows x
    grains x heights, most of it zero above the bed), bit for bit."""
    rng = np.random.default_rng(7)
    windows, grains, heights = 3, 300, 120
    d = np.exp(rng.normal(np.log(250 * UM), 0.35, grains))
    top = rng.integers(0, heights, grains)  # each grain reaches up to its own height
    Qz = rng.random((windows, grains, heights)) * (np.arange(heights)[None, None, :] <= top[None, :, None])
    Qz[:, :, ::7] *= -0.2  # some upwind samples
    out = flux_outputs(Qz.sum(axis=2), Qz, d, np.array([2.0, 1.0, 0.5]))
    inv = 1.0 / np.array([2.0, 1.0, 0.5])
    for w in range(windows):
        ref = _profile_column_by_column(d, Qz[w] * inv[w])
        got = out["d50_transport_profile"][w]
        np.testing.assert_array_equal(np.isnan(got), np.isnan(ref))
        assert np.array_equal(got[~np.isnan(ref)], ref[~np.isnan(ref)])


def test_flux_averages_observer_writes_every_grain_and_the_windows_as_run():
    """The observer of Eq. 14-15 (FluxAverages.variables) on a stand-in for a simulation: two mobile grains and
    one fixed, two windows, the run stopped at 3 s. Every grain gets a flux (the fixed one zero), the diameters
    are read in the user's order, and a window's end is clipped to the time run."""
    from types import SimpleNamespace

    from saltation.kernels.layout import D
    from saltation.observe.fluxes import FluxAverages

    Qz = np.zeros((2, 2, 2))
    Qz[:, 0, 0] = 4.0  # grain 0 (300 um, user order): lower slab
    Qz[:, 1, 1] = 2.0  # grain 1 (100 um): upper slab
    diameters = np.array([300 * UM, 100 * UM, 250 * UM])  # the third grain is fixed

    def user_rows(rows):
        assert list(rows) == [D]
        return diameters[None, :]

    sim = SimpleNamespace(mobile_count=2, grain_count=3, Qg=Qz.sum(axis=2), Qz=Qz, wtime=np.array([2.0, 0.5]), time=3.0,
                          windows=np.array([[0.0, 5.0], [2.5, math.inf]]), user_rows=user_rows)
    out = FluxAverages().variables(sim)
    np.testing.assert_array_equal(out["grain_flux"], [[2.0, 1.0, 0.0], [8.0, 4.0, 0.0]])
    np.testing.assert_array_equal(out["total_flux"], [3.0, 12.0])
    np.testing.assert_array_equal(out["d50_transport"], [300 * UM, 300 * UM])
    np.testing.assert_array_equal(out["d50_transport_profile"], [[300 * UM, 100 * UM], [300 * UM, 100 * UM]])
    np.testing.assert_array_equal(out["window_start"], [0.0, 2.5])
    np.testing.assert_array_equal(out["window_end"], [3.0, 3.0])
    np.testing.assert_array_equal(out["window_length"], [2.0, 0.5])
