"""AeoLiS's Bagnold form fitted to an ensemble (studies/paper/transport_law.py): by hand, and on a summary made from
known constants."""

import math

import numpy as np
import pytest
import xarray as xr

from saltation.studies.paper.transport_law import bagnold_flux, bagnold_rates, fit_bagnold, transport_law_table


def test_the_bagnold_flux_by_hand():
    rho_a, rho_g, g = 1.225, 2700.0, 9.81
    d = np.array([150e-6, 250e-6, 2e-3])
    w = np.array([0.3, 0.5, 0.2])
    u = 0.35
    uth = 0.085 * np.sqrt((rho_g - rho_a) / rho_a * g * d)
    assert uth[2] > u  # the 2 mm fraction is below its threshold: it carries nothing
    expect = sum(wi * 1.5 * rho_a / g * (u - ui) ** 3 for wi, ui in zip(w[:2], uth[:2]))
    assert bagnold_flux(u, d, w, 1.5, 0.085) == pytest.approx(expect, rel=1e-12)
    r = bagnold_rates(u, d, w, 0.085)  # against its own bed weights w
    q = w * np.clip(u - uth, 0, None) ** 3
    assert np.allclose(r, q / q.sum() / w, rtol=1e-12) and r[2] == 0.0
    assert np.allclose(bagnold_rates(u, d, w, 0.0), 1.0)  # no threshold: no size dependence at all


def _summary(cb, aa):
    """sigma_phi (0.3) x shields (0.02 ... 0.07) x seed (3): rho_p Q = the Bagnold form of the bed's fractions at
    (cb, aa), times 0.99, 1.00, 1.01 over the seeds (so its mean is the form's), and the size classes' fractions."""
    theta = np.array([0.02, 0.03, 0.04, 0.05, 0.06, 0.07])
    d = 250e-6 * 2.0 ** np.linspace(-0.6, 0.6, 7)
    vf = np.exp(-0.5 * (np.log2(d / 250e-6) / 0.3) ** 2)
    vf /= vf.sum()
    af = vf / d
    af /= af.sum()
    rho_p, rho_a, g = 2700.0, 1.225, 9.81
    mass = np.zeros((1, 6, 3, 2))
    for k, t in enumerate(theta):
        u = math.sqrt(t * (rho_p - rho_a) * g * 250e-6 / rho_a)
        for j, f in enumerate((0.99, 1.0, 1.01)):
            mass[0, k, j, :] = f * bagnold_flux(u, d, vf, cb, aa, rho_a, rho_p)
    q = mass / rho_p
    scale = 250e-6 * np.sqrt((rho_p / rho_a - 1) * g * 250e-6)
    dims3, dims4 = ("sigma_phi", "shields", "seed"), ("sigma_phi", "shields", "seed", "window")
    tf = np.broadcast_to(af, (1, 6, 3, 2, 7)).copy()
    return xr.Dataset({"mass_flux": (dims4, mass), "total_flux": (dims4, q), "scaled_flux": (dims4, q / scale),
                       "d50_transport": (dims4, np.full(mass.shape, 2e-4)),
                       "d50_bed": (dims3, np.full((1, 6, 3), 250e-6)), "run_complete": (dims3, np.ones((1, 6, 3))),
                       "bed_volume_fraction": (dims3 + ("diameter",), np.broadcast_to(vf, (1, 6, 3, 7)).copy()),
                       "bed_area_fraction": (dims3 + ("diameter",), np.broadcast_to(af, (1, 6, 3, 7)).copy()),
                       "bed_grain_count": (dims3 + ("diameter",), np.full((1, 6, 3, 7), 50.0)),
                       "transport_fraction": (dims4 + ("diameter",), tf)},
                      coords={"sigma_phi": [0.3], "shields": theta, "seed": [1, 2, 3], "diameter": d,
                              "window": ["transient", "steady"]})


def test_the_fit_gives_back_the_constants_that_made_the_flux():
    res = fit_bagnold(_summary(2.2, 0.07))[0.3]
    assert res["cb"] == pytest.approx(2.2, rel=1e-5) and res["aa"] == pytest.approx(0.07, rel=1e-5)
    assert res["chi2_dof"] == pytest.approx(0.0, abs=1e-8) and res["cb_se"] > 0 and res["aa_se"] > 0
    assert all(row[5] == pytest.approx(row[2], rel=1e-6) for row in res["rows"])
    # the transport fractions equal the flux weights: r_i = 1 for every class, no crossing
    assert math.isnan(res["crossover_dem"])
    # the fitted form's own rate q_i / (w_i Q) at Theta = 0.04, recomputed here: finest and at d50,b
    d = 250e-6 * 2.0 ** np.linspace(-0.6, 0.6, 7)
    vf = np.exp(-0.5 * (np.log2(d / 250e-6) / 0.3) ** 2)
    vf /= vf.sum()
    u = math.sqrt(0.04 * (2700 - 1.225) * 9.81 * 250e-6 / 1.225)
    g3 = np.clip(u - 0.07 * np.sqrt((2700 - 1.225) / 1.225 * 9.81 * d), 0, None) ** 3
    r = g3 / np.sum(vf * g3)
    assert res["fine_rate_fit"] == pytest.approx(r[0], rel=1e-4) and res["coarse_rate_fit"] == pytest.approx(r[3],
                                                                                                          rel=1e-4)
    assert res["fine_rate_fit"] > 1.0 > res["coarse_rate_fit"]
    assert "| 0.3 | 2.20 ± " in transport_law_table(_summary(2.2, 0.07))
