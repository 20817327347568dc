"""The statistics behind a verdict (studies/paper/verdicts.py), against independent computations: the exact
binomial interval from the beta quantiles it is defined by, the two one-sided tests from the t distribution by
hand and by simulation, the paired differences by hand."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from saltation.studies.paper.verdicts import (binomial_interval, equivalence, fraction_verdict, paired_differences,
                                              paired_equivalence, seeds_to_decide_equivalence,
                                              seeds_to_decide_fraction)


@settings(max_examples=80, deadline=None)
@given(n=st.integers(1, 200), data=st.data())
def test_the_exact_interval_is_the_beta_quantiles(n, data):
    """Clopper-Pearson: lo = B(a/2; k, n-k+1) (0 at k = 0), hi = B(1-a/2; k+1, n-k) (1 at k = n)."""
    k = data.draw(st.integers(0, n))
    lo, hi = binomial_interval(k, n)
    ref_lo = 0.0 if k == 0 else stats.beta.ppf(0.025, k, n - k + 1)
    ref_hi = 1.0 if k == n else stats.beta.ppf(0.975, k + 1, n - k)
    assert lo == pytest.approx(ref_lo, abs=1e-9) and hi == pytest.approx(ref_hi, abs=1e-9)
    assert lo <= k / n <= hi


def test_the_issues_example_one_of_three_cannot_decide():
    """1 of 3 seeds: 0.008-0.91, neither above nor below one half; 3 of 3 (0.29-1) and 5 of 5 (0.478-1, the
    lower bound 0.025^(1/5)) are undecided too; 6 of 6 (0.54-1) is the first all-moving count above it."""
    lo, hi = binomial_interval(1, 3)
    assert (round(lo, 3), round(hi, 2)) == (0.008, 0.91)
    assert fraction_verdict(1, 3) == "undecided" and fraction_verdict(3, 3) == "undecided"
    assert fraction_verdict(5, 5) == "undecided" and fraction_verdict(6, 6) == "above"
    assert fraction_verdict(0, 6) == "below"
    assert seeds_to_decide_fraction(3, 3) == 6 and seeds_to_decide_fraction(6, 6) == 6
    assert seeds_to_decide_fraction(2, 4) is None


def test_equivalence_by_hand():
    """mean 0.02 +- 0.03 on 10 dof within +-0.1: t(0.95, 10) = 1.8125, interval 0.02 +- 0.0544; the p values
    are the t tails at (0.02 + 0.1)/0.03 = 4 and (0.02 - 0.1)/0.03 = -2.67."""
    r = equivalence(0.02, 0.03, 10, 0.1)
    assert r["low"] == pytest.approx(0.02 - 1.8124611 * 0.03, rel=1e-6)
    assert r["high"] == pytest.approx(0.02 + 1.8124611 * 0.03, rel=1e-6)
    assert r["p"] == pytest.approx(max(stats.t.sf(4.0, 10), stats.t.cdf(-8 / 3, 10)), rel=1e-12)
    assert r["verdict"] == "holds" and r["p"] < 0.05
    assert equivalence(0.3, 0.03, 10, 0.1)["verdict"] == "fails"
    assert equivalence(0.09, 0.03, 10, 0.1)["verdict"] == "undecided"


def test_the_two_one_sided_tests_keep_their_size_by_simulation():
    """An effect exactly on the margin is declared equivalent in at most 5 % of samples (the size of TOST at
    alpha = 0.05): 20,000 samples of 8 paired seeds; the binomial SE of the rate is 0.0015, so < 0.055."""
    rng = np.random.default_rng(7)
    x = rng.normal(0.1, 1.0, size=(20_000, 8))
    m, s = x.mean(axis=1), x.std(axis=1, ddof=1) / math.sqrt(8)
    rate = np.mean([equivalence(a, b, 7, 0.1)["verdict"] == "holds" for a, b in zip(m, s)])
    assert rate < 0.055


def test_paired_differences_by_hand_and_nan_pairs_left_out():
    a = [1.0, 2.0, 4.0, math.nan]
    b = [0.5, 1.0, 3.0, 1.0]
    mean, se, n = paired_differences(a, b)
    d = np.array([0.5, 1.0, 1.0])
    assert n == 3 and mean == pytest.approx(d.mean()) and se == pytest.approx(d.std(ddof=1) / math.sqrt(3))
    r = paired_equivalence(a, b, 2.0)
    assert r["n"] == 3 and r["dof"] == 2
    assert paired_equivalence([1.0], [0.5], 1.0)["verdict"] == "undecided"
    with pytest.raises(ValueError):
        paired_differences([1.0, 2.0], [1.0])


def test_seeds_to_decide_an_equivalence():
    """An effect of 0.02 with a seed scatter of 0.1 within +-0.1: the smallest n whose interval
    0.02 +- t(0.95, n-1) 0.1/sqrt(n) lies inside, found here by a plain search over n."""
    n = seeds_to_decide_equivalence(0.02, 0.1, 0.1)
    ref = next(m for m in range(2, 1000) if 0.02 + stats.t.ppf(0.95, m - 1) * 0.1 / math.sqrt(m) < 0.1)
    assert n == ref
    assert seeds_to_decide_equivalence(0.1, 0.1, 0.1) is None


def test_group_equivalence_is_the_two_one_sided_tests_written_out():
    """Two groups of three seeds, means 1.0 and 1.3 (grand mean 1.15): each deviates by -+0.1304 from it; the scatter
    pooled within the groups is s^2 = sum (x/m - 1)^2 / 4; the variance of m_1 - M is s^2 [(1/2)^2 m_1^2 / 3 +
    m_2^2 / (4 * 3)] (and the same with 1 and 2 swapped), over M^2; the 90 % interval t_(0.95, 4) SE either side.
    Against +-10 % neither interval lies inside nor wholly outside: undecided; against +-40 % both inside: holds;
    against +-5 %, with the scatter pooled over many more seeds (s = 0.01, 100 dof), both wholly outside: fails."""
    from scipy import stats as st

    from saltation.studies.paper.verdicts import group_equivalence

    a, b = np.array([1.0, 1.1, 0.9]), np.array([1.3, 1.4, 1.2])
    m1, m2 = a.mean(), b.mean()
    M = 0.5 * (m1 + m2)
    s2 = (np.sum((a / m1 - 1) ** 2) + np.sum((b / m2 - 1) ** 2)) / 4
    se1 = np.sqrt(s2 * (0.25 * m1**2 / 3 + m2**2 / 12)) / M
    t = st.t.ppf(0.95, 4)
    r = group_equivalence([a, b], 0.1)
    g1 = r["groups"][0]
    assert g1["mean"] == pytest.approx(m1 / M - 1, rel=1e-12) and g1["se"] == pytest.approx(se1, rel=1e-12)
    assert (g1["low"], g1["high"]) == pytest.approx((m1 / M - 1 - t * se1, m1 / M - 1 + t * se1), rel=1e-12)
    assert r["verdict"] == "undecided" and r["dof"] == 4 and r["seeds"] >= 4
    assert group_equivalence([a, b], 0.4)["verdict"] == "holds"
    assert group_equivalence([a, b], 0.05, scatter=(0.01, 100))["verdict"] == "fails"
    assert group_equivalence([a], 0.1)["verdict"] == "undecided"  # one group compares with nothing
