"""Two settings on the same beds (studies/paper/paired.py): paired differences and their tests by hand."""

import numpy as np
import pytest
import xarray as xr
from scipy import stats

from saltation.studies.paper.paired import paired_cells, paired_table


def _summary(q_a, q_b, d_a, d_b):
    """sigma_phi (0.5) x shields (0.04) x absolute_wind (False, True) x seed (5): the given steady Q and d50,t
    (a Q of 0: no transport)."""
    n = len(q_a)
    q = np.zeros((1, 1, 2, n, 2))
    d = np.full((1, 1, 2, n, 2), np.nan)
    q[0, 0, 0, :, 1], q[0, 0, 1, :, 1] = q_a, q_b
    q[..., 0] = q[..., 1]
    d[0, 0, 0, :, 1], d[0, 0, 1, :, 1] = d_a, d_b
    d[..., 0] = d[..., 1]
    dims = ("sigma_phi", "shields", "absolute_wind", "seed", "window")
    scale = 250e-6 * np.sqrt((2700 / 1.225 - 1) * 9.81 * 250e-6)
    return xr.Dataset({"total_flux": (dims, q), "scaled_flux": (dims, q / scale), "mass_flux": (dims, q * 2700),
                       "d50_transport": (dims, np.where(q > 0, d, np.nan)),
                       "run_complete": (dims[:-1], np.ones((1, 1, 2, n)))},
                      coords={"sigma_phi": [0.5], "shields": [0.04], "absolute_wind": [False, True],
                              "seed": np.arange(1, n + 1), "window": ["transient", "steady"]})


def test_the_paired_differences_and_their_two_one_sided_tests_by_hand(capsys):
    q_a = np.array([3.0e-5, 3.2e-5, 2.9e-5, 3.4e-5, 0.0])
    q_b = np.array([3.1e-5, 3.2e-5, 3.0e-5, 3.4e-5, 3.0e-5])  # seed 5 moves only under b
    d_a = np.array([130e-6, 132e-6, 128e-6, 131e-6, 130e-6])
    d_b = d_a - np.array([2e-6, 3e-6, 1e-6, 4e-6, 0.0])
    res = paired_cells(_summary(q_a, q_b, d_a, d_b), "absolute_wind")
    assert res["values"] == (False, True)
    row = res["cells"][0]
    assert row["n"] == 4 and row["onset_a"] == (4, 5) and row["onset_b"] == (5, 5)
    ref = q_a[:4].mean()
    diff = (q_b[:4] - q_a[:4]) / ref
    se = diff.std(ddof=1) / 2
    t = stats.t.ppf(0.95, 3)
    assert row["Q"]["mean"] == pytest.approx(diff.mean(), rel=1e-12)
    assert row["Q"]["low"] == pytest.approx(diff.mean() - t * se, rel=1e-9)
    assert row["Q"]["high"] == pytest.approx(diff.mean() + t * se, rel=1e-9)
    assert row["Q"]["verdict"] == ("holds" if -0.05 < diff.mean() - t * se and diff.mean() + t * se < 0.05
                                   else "undecided")
    dd = (d_b[:4] - d_a[:4]) / d_a[:4].mean()
    assert row["d50t"]["mean"] == pytest.approx(dd.mean(), rel=1e-12)
    assert row["onset"]["mean"] == pytest.approx(0.2) and row["onset"]["n"] == 5
    text = paired_table(_summary(q_a, q_b, d_a, d_b), "absolute_wind")
    assert "| sigma_phi 0.5, shields 0.04 | 4 |" in text and "4/5 / 5/5" in text


def test_a_dimension_without_two_values_is_refused():
    from saltation.core.errors import SceneError

    ds = _summary(np.ones(3) * 3e-5, np.ones(3) * 3e-5, np.ones(3) * 1e-4, np.ones(3) * 1e-4)
    with pytest.raises(SceneError, match="--dim"):
        paired_cells(ds, "shields")


def test_the_pooled_row_averages_each_seeds_differences_over_theta_and_tests_over_seeds():
    """Two Theta cells on the same six beds: the pooled difference of a seed is the mean of its relative
    differences over the two cells, and the test is over the seeds (not the cell pairs), computed here by hand.
    Seed 5 moves under both settings at the first Theta only, so it is left out (its mean would be over
    another set of cells); seed 6 moves in neither cell and is not counted at all. An undecided cell says how
    many seeds would decide it."""
    a1 = np.array([3.0e-5, 3.2e-5, 2.9e-5, 3.4e-5, 3.1e-5, 0.0])
    b1 = a1 * np.array([1.02, 0.99, 1.03, 1.00, 1.01, 1.0])
    a2 = np.array([5.0e-5, 5.5e-5, 5.2e-5, 5.1e-5, 0.0, 0.0])
    b2 = a2 * np.array([1.04, 0.97, 1.10, 1.01, 1.0, 1.0])
    d = np.full(6, 130e-6)
    one, two = (_summary(qa, qb, d, d - 1e-6) for qa, qb in ((a1, b1), (a2, b2)))
    ds = xr.concat([one, two.assign_coords(shields=[0.05])], dim="shields")
    res = paired_cells(ds, "absolute_wind")
    assert len(res["cells"]) == 2 and len(res["pooled"]) == 1
    pooled = res["pooled"][0]
    r1 = (b1[:5] - a1[:5]) / a1[:5].mean()
    r2 = (b2[:4] - a2[:4]) / a2[:4].mean()
    per_seed = (r1[:4] + r2) / 2
    se = per_seed.std(ddof=1) / np.sqrt(4)
    t = stats.t.ppf(0.95, 3)
    q = pooled["Q"]
    assert q["n"] == 4 and q["cells"] == 2 and q["left_out"] == 1
    assert q["mean"] == pytest.approx(per_seed.mean(), rel=1e-12)
    assert q["low"] == pytest.approx(per_seed.mean() - t * se, rel=1e-9)
    assert pooled["d50t"]["mean"] == pytest.approx(-1e-6 / 130e-6, rel=1e-9)
    text = paired_table(ds, "absolute_wind")
    assert "all shields (seed means) | 4 seeds |" in text and "over 2 cells, 4 seeds (1 left out)" in text
    cell2 = next(line for line in text.splitlines() if "shields 0.05 |" in line)
    assert "undecided (~" in cell2  # Q at the second Theta: +2.9 % +- 2.8 % (SE) over 4 pairs
