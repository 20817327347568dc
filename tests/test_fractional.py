"""The fractional transport rate (studies/paper/fractional.py) on a summary made to have a known one."""

import math

import numpy as np
import pytest
import xarray as xr

from saltation.studies.paper.fractional import crossover, fractional_rates, fractional_table, largest_moving


def test_crossover_and_largest_moving_by_hand():
    x = [0.5, 0.8, 1.0, 1.25]
    assert crossover(x, [3.0, 1.5, 0.5, 0.0]) == pytest.approx(math.exp(math.log(0.8) + 0.5 * math.log(1.25)))
    assert math.isnan(crossover(x, [0.5, 0.4, 0.3, 0.2]))
    assert largest_moving(x, [3.0, 1.5, 0.04, 0.0]) == 0.8
    assert math.isnan(largest_moving(x, [0.0] * 4))


def _summary(rates, counts):
    """sigma_phi (0.5) x shields (0.04) x seed (3) x diameter (4 classes); the bed's area fractions f_i and the
    transport fractions f_i r_i / sum (the rates times a seed's factor, renormalised)."""
    d = np.array([100e-6, 160e-6, 250e-6, 400e-6])
    f = np.array([0.2, 0.3, 0.3, 0.2])
    tf = np.zeros((1, 1, 3, 2, 4))
    for k, r in enumerate(rates):
        q = f * np.asarray(r)
        tf[0, 0, k, :, :] = q / q.sum()
    dims4 = ("sigma_phi", "shields", "seed", "diameter")
    q = np.full((1, 1, 3, 2), 0.02)
    scale = 250e-6 * np.sqrt((2700 / 1.225 - 1) * 9.81 * 250e-6)
    return xr.Dataset({"transport_fraction": (("sigma_phi", "shields", "seed", "window", "diameter"), tf),
                       "bed_area_fraction": (dims4, np.broadcast_to(f, (1, 1, 3, 4)).copy()),
                       "bed_grain_count": (dims4, np.broadcast_to(counts, (1, 1, 3, 4)).astype(float).copy()),
                       "d50_bed": (dims4[:3], np.full((1, 1, 3), 250e-6)),
                       "scaled_flux": (("sigma_phi", "shields", "seed", "window"), q),
                       "total_flux": (("sigma_phi", "shields", "seed", "window"), q * scale),
                       "mass_flux": (("sigma_phi", "shields", "seed", "window"), q * scale * 2700),
                       "d50_transport": (("sigma_phi", "shields", "seed", "window"), np.full((1, 1, 3, 2), 2e-4)),
                       "run_complete": (dims4[:3], np.ones((1, 1, 3)))},
                      coords={"sigma_phi": [0.5], "shields": [0.04], "seed": [1, 2, 3], "diameter": d,
                              "window": ["transient", "steady"]})


def test_the_rates_are_the_transport_fractions_over_the_bed_fractions():
    # rates whose f-weighted mean is 1 (so the renormalisation keeps them): sum f r = 0.2*2 + 0.3*1.5 + 0.3*0.5
    # + 0.2*0.0 = 1.0
    base = np.array([2.0, 1.5, 0.5, 0.0])
    res = fractional_rates(_summary([base, base, base], [50, 50, 50, 50]))
    r = res[(0.5, 0.04)]
    assert r["seeds"] == 3 and np.allclose(r["x"], [0.4, 0.64, 1.0, 1.6])
    assert np.allclose(r["rate"], base, atol=1e-12) and np.allclose(r["rate_se"], 0.0, atol=1e-12)
    expect = math.exp(math.log(0.64) + (1.5 - 1.0) / (1.5 - 0.5) * (math.log(1.0) - math.log(0.64)))
    assert r["crossover"][0] == pytest.approx(expect) and r["largest"][0] == pytest.approx(1.0)
    # a class with fewer than 10 grains in a moving seed's bed is left out
    few = fractional_rates(_summary([base, base, base], [5, 50, 50, 50]))[(0.5, 0.04)]
    assert np.allclose(few["x"], [0.64, 1.0, 1.6])
    assert "| 0.5 | 0.80 ± 0.00 (3) |" in fractional_table(_summary([base, base, base], [50, 50, 50, 50]))


def test_the_seed_scatter_gives_the_standard_errors():
    a = np.array([2.0, 1.5, 0.5, 0.0])
    b = np.array([2.5, 1.0, 0.5, 0.25])  # sum f r = 0.5 + 0.3 + 0.15 + 0.05 = 1.0
    c = np.array([1.5, 2.0, 0.5, -0.25 + 0.25])  # 0.3 + 0.6 + 0.15 + 0 = 1.05: renormalised below
    res = fractional_rates(_summary([a, b, c], [50] * 4))[(0.5, 0.04)]
    f = np.array([0.2, 0.3, 0.3, 0.2])
    rates = np.array([r / np.sum(f * r) for r in (a, b, c)])
    assert np.allclose(res["rate"], rates.mean(axis=0), atol=1e-12)
    assert np.allclose(res["rate_se"], rates.std(axis=0, ddof=1) / np.sqrt(3), atol=1e-12)
