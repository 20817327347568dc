"""Whether the sorting survives a change of law (studies/paper/sorting.py): d50,t / d50,b per sample under two
variants, compared with an independent Welch t-test (scipy.stats.ttest_ind) and by the rule written out."""

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from saltation.studies.paper.sorting import compare_sorting, seed_ratios, sorting_table

D50B = 250e-6
SIGMAS = [0.0, 0.5]
THETAS = [0.02, 0.04, 0.06]


def _ensemble(ratio, moving):
    """A summary of (sigma_phi, shields, variant, seed): ``ratio`` d50,t / d50,b and ``moving`` (bool) per member."""
    shape = ratio.shape
    q = np.where(moving, 0.02, 1e-6)
    dims = ("sigma_phi", "shields", "variant", "seed")
    return xr.Dataset({"d50_transport": (dims + ("window",), (ratio * D50B)[..., None]),
                       "d50_bed": (dims, np.full(shape, D50B)),
                       "scaled_flux": (dims + ("window",), q[..., None]),
                       "run_complete": (dims, np.ones(shape))},
                      coords={"sigma_phi": SIGMAS, "shields": THETAS, "variant": ["table1", "constant"],
                              "seed": [1, 2, 3, 4][:shape[3]], "window": ["steady"]})


def test_the_difference_and_its_interval_are_welchs():
    """sigma_phi = 0.5: each seed's ratio averaged over the Theta at which it moves (a seed idle at 0.02 averaged
    over the other two), then Welch's two-sample interval at 90 %, as scipy computes it from the seed values."""
    rng = np.random.default_rng(3)
    ratio = np.ones((2, 3, 2, 4))
    ratio[1, :, 0] = 0.53 + 0.01 * rng.standard_normal((3, 4))
    ratio[1, :, 1] = 0.56 + 0.03 * rng.standard_normal((3, 4))
    moving = np.ones(ratio.shape, bool)
    moving[1, 0, 1, 2] = False  # constant law, seed 3 idle at Theta 0.02
    ds = _ensemble(ratio, moving)
    a = ratio[1, :, 0].mean(axis=0)
    b = np.array([ratio[1, :, 1, k][moving[1, :, 1, k]].mean() for k in range(4)])
    assert seed_ratios(ds, "constant", 0.5) == pytest.approx(b, rel=1e-12)
    (row0, row) = compare_sorting(ds)
    res = stats.ttest_ind(b, a, equal_var=False)
    lo, hi = res.confidence_interval(0.90)
    assert row["diff"] == pytest.approx(b.mean() - a.mean(), rel=1e-12)
    assert row["dof"] == pytest.approx(res.df, rel=1e-9)
    assert (row["low"], row["high"]) == (pytest.approx(lo, rel=1e-9), pytest.approx(hi, rel=1e-9))
    inside = -0.05 < lo and hi < 0.05
    outside = hi < -0.05 or lo > 0.05
    assert row["verdict"] == ("holds" if inside else "fails" if outside else "undecided")
    assert row0["sigma_phi"] == 0.0 and row0["verdict"] == "holds" and "no spread" in row0["note"]


def test_a_shift_beyond_the_margin_fails_and_one_within_the_noise_is_undecided():
    ratio = np.ones((2, 3, 2, 3))
    base = np.array([0.52, 0.53, 0.54])
    ratio[1, :, 0] = base
    ratio[1, :, 1] = base + 0.10  # a clear shift of 0.10, tight seeds: the interval lies beyond +0.05
    ds = _ensemble(ratio, np.ones(ratio.shape, bool))
    assert compare_sorting(ds)[1]["verdict"] == "fails"
    ratio[1, :, 1] = np.array([0.40, 0.55, 0.70])  # no shift, but the scatter of three seeds is wide
    ds = _ensemble(ratio, np.ones(ratio.shape, bool))
    row = compare_sorting(ds)[1]
    assert row["verdict"] == "undecided" and row["low"] < -0.05 < 0.05 < row["high"]
    out = sorting_table(ds)
    assert "| constant | 0.5 |" in out and "**undecided**" in out and "90 % interval" in out


def test_fewer_than_two_moving_seeds_decide_nothing():
    ratio = np.full((2, 3, 2, 3), 0.5)
    moving = np.ones(ratio.shape, bool)
    moving[1, :, 1, 1:] = False  # the constant law moves in one seed only
    row = compare_sorting(_ensemble(ratio, moving))[1]
    assert row["var"][2] == 1 and row["verdict"] == "undecided" and "fewer than two" in row["note"]
