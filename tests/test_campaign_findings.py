"""The study's statistics on synthetic summaries: the findings and their verdicts, the ensemble statistics,
summaries combined along seed, the sensitivity, the flux level and the height profiles."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from saltation.campaign import load_campaign, run_campaign
from saltation.campaign.executors import ProcessExecutor
from saltation.campaign.runner import Log
from saltation.core.paths import cache_dir
from saltation.core.errors import SceneError

from campaign_support import FINDINGS_USE, MEMBER, MINI  # noqa: F401


SIGMAS = [0.0, 0.1, 0.3, 0.5]


THETAS = [0.01, 0.02, 0.04, 0.08]


Q_OF_THETA = [1e-5, 3e-5, 8e-5]  # steady Q at Theta = 0.02, 0.04, 0.08 (times a factor per sigma_phi)


ZB = 0.00525  # bed surface, 0.25 mm above the 5 mm node: nodes at -0.25, 0.75 ... mm above it (none at 0, 2, 6 cm)


Z = np.arange(101) * 1e-3


D50B = 250e-6


RHO_P, RHO_F, G = 2700.0, 1.225, 9.81  # the paper scene's


SCALE = D50B * np.sqrt((RHO_P / RHO_F - 1) * G * D50B)  # Q* = Q / SCALE; 5.81e-4 m^2/s






def _synthetic_dataset(factor=(0.9, 1.0, 1.1, 1.0), at_001=(0.0, 0.0, 0.0, 2e-6), off=(),
                       ratio=(1.0, 0.96, 0.88, 0.80), over_theta=(0.95, 1.0, 1.05), d50_at=(300, 250, 230),
                       low_share=(0.60, 0.62, 0.64, 0.66), efold_mm=(8.0, 7.0, 6.0, 5.0)):
    """One seed's summary (no seed dimension). Steady window:

    - Q(sigma_i, Theta_j) = Q_OF_THETA[j] * factor[i] for Theta >= 0.02, at_001[i] at Theta = 0.01, 0 at the
      (sigma_phi, Theta) in ``off``; Q* = Q / SCALE (so Q > 5.8e-8 m^2/s transports), rho_p Q = RHO_P Q;
    - d50,t = D50B * ratio[i] * over_theta[j] for Theta >= 0.02 (NaN without transport), d50,b = D50B;
    - d50,t(z) = d50_at (um) at the nodes 0, 1 and 3 cm above the bed surface (flat around each of them);
    - q(z): a tent between the first and the last node below 2 cm above the bed holding low_share[i] of Q
      (zero at the nodes around h = 0 and h = 2 cm, so that the integral from exactly there to exactly there, linear
      between nodes, is low_share Q), then Q (1 - low_share) / L exp(-(h - 2 cm) / L), L = efold_mm, from the
      first node above 2.1 cm on (a pure exponential: the fit over 2-6 cm returns L).

    The transient window holds other values (no sorting by size, the same Q everywhere), so that a finding
    measured on it would come out differently.
    """
    ns, nt, nz = len(SIGMAS), len(THETAS), len(Z)
    h = Z - ZB
    q = np.zeros((ns, nt))
    q[:, 0] = at_001
    q[:, 1:] = np.outer(factor, Q_OF_THETA)
    for s, t in off:
        q[SIGMAS.index(s), THETAS.index(t)] = 0.0
    d50t = D50B * np.outer(ratio, [np.nan, *over_theta])
    d50t[:, 0] = D50B * np.asarray(ratio)
    d50t[q == 0] = np.nan
    d50z = 1e-6 * np.interp(h, [-0.001, 0.0005, 0.009, 0.0105, 0.029, 0.0305],
                            np.repeat(np.asarray(d50_at, float), 2))
    low = (h > 0) & (h < 0.02)
    k = np.flatnonzero(low)  # 19 nodes, h = 0.75 ... 19.75 mm
    tent = np.interp(h, [h[k[0]], h[k[9]], h[k[-1]]], [0.0, 1.0, 0.0]) * low
    tent /= 0.5 * (h[k[-1]] - h[k[0]])  # unit area
    profile = np.zeros((ns, nt, nz))
    for i in range(ns):
        L = efold_mm[i] * 1e-3
        shape = low_share[i] * tent + np.where(h >= 0.021, (1 - low_share[i]) / L * np.exp(-(h - 0.02) / L), 0.0)
        profile[i] = q[i][:, None] * shape[None, :]
    Q = np.stack([np.full((ns, nt), 1e-5), q], axis=-1)
    D = np.stack([np.full((ns, nt), D50B), d50t], axis=-1)
    P = np.stack([np.full((ns, nt, nz), 1e-3), profile], axis=2)
    DZ = np.stack([np.full((ns, nt, nz), D50B), np.broadcast_to(d50z, (ns, nt, nz))], axis=2)
    dims = FINDINGS_USE
    return xr.Dataset({"total_flux": (dims["total_flux"], Q), "d50_transport": (dims["d50_transport"], D),
                       "scaled_flux": (dims["scaled_flux"], Q / SCALE), "mass_flux": (dims["mass_flux"], RHO_P * Q),
                       "d50_bed": (dims["d50_bed"], np.full((ns, nt), D50B)),
                       "bed_surface_z": (dims["bed_surface_z"], np.full((ns, nt), ZB)),
                       "run_complete": (dims["run_complete"], np.ones((ns, nt), np.int8)),
                       "flux_profile": (dims["flux_profile"], P),
                       "d50_transport_profile": (dims["d50_transport_profile"], DZ)},
                      coords={"sigma_phi": SIGMAS, "shields": THETAS, "z": Z,
                              "window": np.array(["transient", "steady"], dtype=object)})


def _write(ds, folder):
    folder.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(folder / "summary.nc", engine="netcdf4", encoding={"window": {"dtype": str}})
    return folder


def _synthetic_summary(folder, **change):
    """Write one seed's ``folder/summary.nc`` (:func:`_synthetic_dataset`)."""
    return _write(_synthetic_dataset(**change), folder)


SYNTHETIC_TOML = '[campaign]\nname = "{name}"\nscene = "paper"\n[set]\n"run.overlap_action" = "{action}"\n'


def _ensemble_dataset(per_seed, seeds=None, campaign="synthetic", action="count"):
    """A summary with a dimension seed: one :func:`_synthetic_dataset` per dict of ``per_seed`` (seeds 1, 2 ...),
    each member with a digest of its own, from a campaign with ``[set] run.overlap_action = action``."""
    seeds = seeds or list(range(1, len(per_seed) + 1))
    ds = xr.concat([_synthetic_dataset(**kw) for kw in per_seed], dim="seed").assign_coords(seed=seeds)
    ds = ds.transpose("sigma_phi", "shields", "seed", ...)
    digests = np.array([[[f"s{s:g}-t{t:g}-k{k}" for k in seeds] for t in THETAS] for s in SIGMAS], dtype=object)
    ds["run_digest"] = (("sigma_phi", "shields", "seed"), digests)
    ds.attrs.update(campaign=campaign, campaign_toml=SYNTHETIC_TOML.format(name=campaign, action=action),
                    diameter_bin_width_phi=0.1)
    return ds


def _ensemble_summary(folder, per_seed, **kw):
    """Write :func:`_ensemble_dataset` as ``folder/summary.nc``."""
    folder.mkdir(parents=True, exist_ok=True)
    _ensemble_dataset(per_seed, **kw).to_netcdf(folder / "summary.nc", engine="netcdf4",
                                                 encoding={"window": {"dtype": str}, "run_digest": {"dtype": str}})
    return folder


NAMES = ["total Q depends on Theta", "d50,t falls as sigma_phi grows", "d50,t falls with height",
         "q(z) is alike for all sigma_phi", "at Theta = 0.01 only sigma_phi = 0.5"]


def test_findings_all_hold_on_a_summary_made_to_agree(tmp_path):
    from saltation.studies.paper.findings import findings_table, measure

    rows = measure(_synthetic_summary(tmp_path / "agree"))
    assert [r["finding"][: len(n)] for r, n in zip(rows, NAMES)] == NAMES and len(rows) == 5
    assert [r["agree"] for r in rows] == [True] * 5
    assert all(isinstance(r["agree"], bool) and r["why"] for r in rows)
    # 1. Q = A(Theta) (0.9, 1, 1.1, 1): coefficient of variation sqrt(0.005) = 7.1 % at every Theta; 8e-5 / 1e-5
    one = rows[0]["measured"]
    assert "Q varies over sigma_phi by 7% " in one and "Theta = 0.02...0.08" in one and "grows 8.0x" in one
    assert "no transport" not in one
    # 2. d50,t / d50,b = ratio by sigma_phi; over Theta (0.95, 1, 1.05): spread sqrt(0.05 / 30) = 4.1 %
    assert rows[1]["measured"] == ("d50,t/d50,b = 0.96 at sigma_phi = 0.1 and 0.80 at 0.5 (mean over Theta >= 0.02 "
                                   "where there is transport; by sigma_phi: 1.00, 0.96, 0.88, 0.80); at sigma_phi = "
                                   "0.5 d50,t varies by 4% over Theta")
    # 3. 300, 250, 230 um at 0, 1, 3 cm: 50 um over the first cm, 20 um over the next two
    assert rows[2]["measured"] == ("sigma_phi = 0.5, Theta = 0.04: d50,t = 300 um at the bed surface, 250 um 1 cm "
                                   "above, 230 um 3 cm above (50 um over the first cm, 10 um/cm above)")
    # 4. the shares and decay heights built in
    four = rows[3]["measured"]
    assert four == ("Theta = 0.04: share of Q in the lowest 2 cm 0.60, 0.62, 0.64, 0.66; e-folding height over "
                    "2-6 cm 8.0, 7.0, 6.0, 5.0 mm (sigma_phi = 0, 0.1, 0.3, 0.5)")
    # 5. only sigma_phi = 0.5 moves at Theta = 0.01 (Q* = 2e-6 / 5.81e-4 = 3.4e-3 > 1e-4)
    assert rows[4]["measured"] == ("steady Q at Theta = 0.01: 0.00e+00, 0.00e+00, 0.00e+00, 2.00e-06 m^2/s "
                                   "(sigma_phi = 0, 0.1, 0.3, 0.5); transporting (Q* > 1e-4): sigma_phi = 0.5")
    # every verdict names the statistic that decided it, with its value
    assert rows[0]["statistic"] == "coefficient of variation over sigma_phi 7%; growth 8.0x"
    assert rows[1]["statistic"] == "steps within 0.02: yes; spread over Theta 4%"
    assert rows[2]["statistic"] == "excess of the near-bed drop 30 um"  # 50 - |250 - 230|
    assert rows[3]["statistic"] == "range of the shares 0.06; decay height falls: yes"
    assert rows[4]["statistic"] == "onset fractions 0/1, 0/1, 0/1, 1/1"
    table = findings_table(tmp_path / "agree" / "summary.nc")
    lines = table.splitlines()
    assert len(lines) == 7 and lines[0] == ("| finding of the paper | this campaign | decided by | agree? | "
                                            "verdict (test, margin) |")
    assert all("| agree (" in line for line in lines[2:])
    assert lines[2].count(" | ") == 4 and "| coefficient of variation over sigma_phi 7%; growth 8.0x |" in lines[2]
    # one seed: the tolerance rules decide findings 1-4; an onset fraction of one seed decides nothing (1/1 has the
    # exact 95 % interval [0.025, 1])
    assert [r["verdict"] for r in rows] == ["holds"] * 4 + ["undecided"]
    assert rows[4]["values"]["intervals"][3] == pytest.approx([0.025, 1.0])
    assert "**undecided**" in lines[6] and "seeds per cell would decide it" in lines[6]


@pytest.mark.parametrize("change, fails, measured", [
    # Q spreads over sigma_phi by sqrt(0.125) = 35 %
    ({"factor": (0.5, 1.0, 1.5, 1.0)}, 0, ["Q varies over sigma_phi by 35% ", "grows 8.0x"]),
    # sigma_phi = 0 does not move at Theta = 0.02
    ({"off": [(0.0, 0.02)]}, 0, ["; no transport for sigma_phi = 0 up to Theta = 0.02"]),
    # d50,t / d50,b rises from sigma_phi = 0.1 to 0.3
    ({"ratio": (1.0, 0.85, 0.90, 0.80)}, 1, ["by sigma_phi: 1.00, 0.85, 0.90, 0.80)", "varies by 4% over"]),
    # d50,t varies over Theta by sqrt(0.06) = 24 %
    ({"over_theta": (0.7, 1.0, 1.3)}, 1, ["0.80 at 0.5", "d50,t varies by 24% over Theta"]),
    # d50,t(z) falls slowly over the first cm, fast above it
    ({"d50_at": (300, 290, 230)}, 2, ["300 um at the bed surface, 290 um 1 cm above, 230 um 3 cm above "
                                      "(10 um over the first cm, 30 um/cm above)"]),
    # q(z) differs between sigma_phi in the lowest 2 cm
    ({"low_share": (0.50, 0.55, 0.60, 0.80)}, 3, ["lowest 2 cm 0.50, 0.55, 0.60, 0.80;", "8.0, 7.0, 6.0, 5.0 mm"]),
    # q(z) decays more slowly above for larger sigma_phi
    ({"efold_mm": (5.0, 6.0, 7.0, 8.0)}, 3, ["0.60, 0.62, 0.64, 0.66;", "2-6 cm 5.0, 6.0, 7.0, 8.0 mm"]),
    # d50,t / d50,b rises from sigma_phi = 0 to 0.1 (the first step counts too)
    ({"ratio": (0.90, 0.96, 0.88, 0.80)}, 1, ["by sigma_phi: 0.90, 0.96, 0.88, 0.80)"]),
    # nothing moves at Theta = 0.01
    ({"at_001": (0.0, 0.0, 0.0, 0.0)}, 4, ["transporting (Q* > 1e-4): sigma_phi = none"]),
    # sigma_phi = 0.5 just below the transport threshold: Q* = 0.9e-4
    ({"at_001": (0.0, 0.0, 0.0, 0.9e-4 * SCALE)}, 4, ["transporting (Q* > 1e-4): sigma_phi = none"]),
    # sigma_phi = 0.3 moves at Theta = 0.01 too
    ({"at_001": (0.0, 0.0, 1e-6, 2e-6)}, 4, ["0.00e+00, 0.00e+00, 1.00e-06, 2.00e-06 m^2/s",
                                              "transporting (Q* > 1e-4): sigma_phi = 0.3, 0.5"]),
])
def test_a_finding_that_fails_is_measured_and_disagrees(tmp_path, change, fails, measured):
    from saltation.studies.paper.findings import findings_table, measure

    rows = measure(_synthetic_summary(tmp_path / "one-fails", **change))
    assert [r["agree"] for r in rows] == [i != fails for i in range(5)]
    for fragment in measured:
        assert fragment in rows[fails]["measured"], rows[fails]["measured"]
    lines = findings_table(tmp_path / "one-fails").splitlines()[2:]
    assert [("| disagree (" in line) for line in lines] == [i == fails for i in range(5)]


@pytest.mark.parametrize("qstar, moves", [(0.9e-4, False), (1.1e-4, True)])
def test_one_definition_of_transport_decides_the_onset(tmp_path, qstar, moves):
    """A member transports when its steady Q* exceeds 1e-4: sigma_phi = 0.5 at Theta = 0.01 just below or just above
    it is counted as still or moving by the onset fraction, the finding and the tables alike."""
    from saltation.studies.paper.statistics import TRANSPORT_THRESHOLD, onset
    from saltation.studies.paper.tables import ensemble_tables
    from saltation.campaign.sources import open_summaries
    from saltation.studies.paper.findings import measure

    assert TRANSPORT_THRESHOLD == 1e-4
    folder = _synthetic_summary(tmp_path / "edge", at_001=(0.0, 0.0, 0.0, qstar * SCALE))
    ds = open_summaries(folder)
    assert float(onset(ds)["onset_fraction"].sel(sigma_phi=0.5, shields=0.01)) == (1.0 if moves else 0.0)
    assert int(ds["transports"].sel(sigma_phi=0.5, shields=0.01)) == moves
    rows = measure(folder)
    assert [r["agree"] for r in rows] == [True, True, True, True, moves]
    assert rows[4]["statistic"] == f"onset fractions 0/1, 0/1, 0/1, {int(moves)}/1"
    assert ("| 0.5 | 1/1 | 1/1 | 1/1 | 1/1 |" if moves else "| 0.5 | 0/1 | 1/1 | 1/1 | 1/1 |") in ensemble_tables(ds)


def test_layer_integral_runs_from_exactly_the_bed_surface_to_exactly_2_cm():
    """The share of Q in the lowest 2 cm integrates q(z), linear between nodes, from the bed surface itself to 2 cm
    above it: with nodes at -0.5, 0.5 ... mm and q = h, the integral is 0.02^2 / 2 = 2e-4 m^2 (the nodes inside
    alone, 0.5 ... 19.5 mm, would give (19.5^2 - 0.5^2) / 2 mm^2 = 1.9e-4)."""
    from saltation.studies.paper.profiles import layer_integral

    h = (np.arange(-1, 60) + 0.5) * 1e-3
    assert layer_integral(h, h, 0.0, 0.02) == pytest.approx(2e-4, rel=1e-12)
    inside = (h > 0) & (h < 0.02)
    assert np.trapezoid(h[inside], h[inside]) == pytest.approx(1.9e-4, rel=1e-12)  # what the nodes alone hold
    assert layer_integral(h, np.full(h.shape, 3.0), 0.0, 0.02) == pytest.approx(0.06, rel=1e-12)
    # a bed surface between nodes: from 0.25 mm to 20.25 mm of q = h: (20.25^2 - 0.25^2) / 2 mm^2
    assert layer_integral(h, h, 0.25e-3, 0.02025) == pytest.approx(205.0e-6, rel=1e-12)


D3 = (-1.0, 0.0, 1.0)  # per-seed offsets, in units of a spread: mean 0, std (ddof = 1) 1, so SE = spread / sqrt(3)


R3 = np.sqrt(3.0)


def test_ensemble_statistics_known_by_hand(tmp_path):
    """Three seeds: Q times 0.9, 1.0, 1.1 everywhere; at (sigma_phi = 0.5, Theta = 0.01) Q = 2e-6, 4e-6 and 0 (the
    third seed does not move). Onset fractions, the means over all and over the moving seeds and their standard
    errors std(ddof = 1) / sqrt(n) are known by hand; summary.nc's ensemble variables and the tables hold them."""
    from saltation.studies.paper.statistics import mean_all, mean_moving, onset
    from saltation.studies.paper.tables import ensemble_tables
    from saltation.campaign.sources import open_summaries

    per_seed = [dict(factor=(m,) * 4, at_001=(0.0, 0.0, 0.0, a)) for m, a in zip((0.9, 1.0, 1.1), (2e-6, 4e-6, 0.0))]
    ds = open_summaries(_ensemble_summary(tmp_path / "three", per_seed))
    on = onset(ds)
    cell = dict(sigma_phi=0.5, shields=0.01)
    assert int(on["seeds_complete"].sel(**cell)) == 3 and int(on["seeds_transporting"].sel(**cell)) == 2
    assert float(on["onset_fraction"].sel(**cell)) == pytest.approx(2 / 3, rel=1e-12)
    assert float(on["onset_fraction"].sel(sigma_phi=0.0, shields=0.01)) == 0.0  # Q = 0 in every seed
    assert float(on["onset_fraction"].sel(sigma_phi=0.5, shields=0.04)) == 1.0
    steady = dict(cell, window="steady")
    # over all seeds, the still one as 0: (2 + 4 + 0) / 3 = 2; std 2, SE 2 / sqrt(3)
    e = mean_all(ds, "total_flux")
    assert float(e.mean.sel(**steady)) == pytest.approx(2e-6, rel=1e-12)
    assert float(e.se.sel(**steady)) == pytest.approx(2e-6 / R3, rel=1e-12) and int(e.n.sel(**steady)) == 3
    # its transient values count as they are: 1e-5 in every seed, SE 0
    assert float(e.mean.sel(**cell, window="transient")) == pytest.approx(1e-5, rel=1e-12)
    assert float(e.se.sel(**cell, window="transient")) == pytest.approx(0.0, abs=1e-20)
    # over the two moving seeds: 3e-6, std sqrt(2) 1e-6, SE 1e-6
    m = mean_moving(ds, "total_flux")
    assert float(m.mean.sel(**steady)) == pytest.approx(3e-6, rel=1e-12)
    assert float(m.se.sel(**steady)) == pytest.approx(1e-6, rel=1e-12) and int(m.n.sel(**steady)) == 2
    # (0.5, 0.04): 3e-5 times 0.9, 1, 1.1: SE 3e-6 / sqrt(3); d50,t = 0.8 d50,b in every seed, SE 0
    at = dict(sigma_phi=0.5, shields=0.04, window="steady")
    assert float(m.se.sel(**at)) == pytest.approx(3e-6 / R3, rel=1e-9)
    d = mean_moving(ds, "d50_transport")
    assert float(d.mean.sel(**at)) == pytest.approx(200e-6, rel=1e-12) and float(d.se.sel(**at)) == pytest.approx(0)
    # summary.nc's variables are the same statistics
    assert ds["transports"].sel(sigma_phi=0.5, shields=0.01).values.tolist() == [1.0, 1.0, 0.0]
    assert float(ds["onset_fraction"].sel(**cell)) == pytest.approx(2 / 3)
    assert float(ds["total_flux_seed_mean"].sel(**steady)) == pytest.approx(2e-6, rel=1e-12)
    assert float(ds["total_flux_seed_se"].sel(**steady)) == pytest.approx(2e-6 / R3, rel=1e-12)
    assert float(ds["total_flux_moving_se"].sel(**steady)) == pytest.approx(1e-6, rel=1e-12)
    assert float(ds["scaled_flux_moving_mean"].sel(**steady)) == pytest.approx(3e-6 / SCALE, rel=1e-12)
    for name in ("onset_fraction", "total_flux_seed_se", "d50_transport_moving_mean"):
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"], name
    # the tables, rho_p = 2700 kg/m^3: 2e-6 m^2/s -> 5.4 g/m/s (SE 3.1), 3e-6 -> 8.1 (SE 2.7); Q_OF_THETA 1e-5, 3e-5,
    # 8e-5 -> 27.0, 81.0, 216.0 g/m/s times 0.9, 1, 1.1: SE 10 % of it / sqrt(3) = 1.6, 4.7, 12.5
    text = ensemble_tables(ds)
    assert "| 0.5 | 2/3 | 3/3 | 3/3 | 3/3 |" in text and "| 0 | 0/3 | 3/3 | 3/3 | 3/3 |" in text
    assert "| 0.5 | 5.4 ± 3.1 | 27.0 ± 1.6 | 81.0 ± 4.7 | 216.0 ± 12.5 |" in text  # over all seeds
    assert "| 0.5 | 8.1 ± 2.7 | 27.0 ± 1.6 | 81.0 ± 4.7 | 216.0 ± 12.5 |" in text  # over the moving seeds
    assert "| 0 | — | 27.0 ± 1.6 | 81.0 ± 4.7 | 216.0 ± 12.5 |" in text  # nothing moves at Theta = 0.01
    assert "| 0.5 | 200.0 ± 0.0 | 190.0 ± 0.0 | 200.0 ± 0.0 | 210.0 ± 0.0 |" in text  # d50,t [um]
    # one seed alone (the third): onset 0 or 1, the values themselves, no standard errors
    one = open_summaries(_synthetic_summary(tmp_path / "one", **per_seed[2]))
    assert float(onset(one)["onset_fraction"].sel(**cell)) == 0.0
    assert float(one["total_flux_moving_mean"].sel(sigma_phi=0.5, shields=0.04, window="steady")) == \
        pytest.approx(3.3e-5, rel=1e-12)
    assert bool(one["total_flux_seed_se"].isnull().all()) and bool(one["d50_transport_moving_se"].isnull().all())
    rows = [line for line in ensemble_tables(one).splitlines() if line.startswith("| ")]
    assert len(rows) == 6 * (1 + 4) and not any("±" in line for line in rows)  # six tables of four samples
    assert "| 0.5 | 0/1 | 1/1 | 1/1 | 1/1 |" in rows


def test_decision_helpers_known_values():
    """chi-square about the weighted mean, z-scores, falls(), mean_se() on numbers worked out by hand."""
    from scipy.special import erfc

    from saltation.studies.paper.statistics import mean_se
    from saltation.studies.paper.findings import falls, homogeneity, zscore

    chi2, dof, p = homogeneity([1.0, 3.0], [1.0, 1.0])  # weighted mean 2: 1 + 1
    assert (chi2, dof) == (2.0, 1) and p == pytest.approx(erfc(1.0), rel=1e-12)  # P(chi2_1 > 2) = erfc(1)
    chi2, dof, p = homogeneity([1.0, 2.0, np.nan], [1.0, 0.5, 1.0])  # weights 1, 4: mean 1.8; 0.8^2 + 4 * 0.2^2
    assert chi2 == pytest.approx(0.8, rel=1e-12) and dof == 1
    assert homogeneity([1.0], [0.1]) == (0.0, 0, 1.0)
    assert zscore(1.0, 0.0) == np.inf and zscore(0.0, 0.0) == 0.0 and np.isnan(zscore(np.nan, 1.0))
    f = falls([1.0, 0.8, 0.5], [0.1, 0.1, 0.1])  # steps -0.2, -0.3 over 0.1 sqrt(2); fall 0.5 over 0.1 sqrt(2)
    assert f["z_rise"] == pytest.approx(-np.sqrt(2), rel=1e-12) and f["z_fall"] == pytest.approx(2.5 * np.sqrt(2))
    assert f["agree"]
    f = falls([1.0, 1.3, 0.5], [0.1, 0.1, 0.1])  # a rise of 0.3 / 0.1414 = 2.1 SE
    assert f["z_rise"] == pytest.approx(1.5 * np.sqrt(2)) and not f["agree"]
    assert not falls([1.0, 0.99], [0.1, 0.1])["agree"]  # a fall of 0.07 SE is no fall
    assert mean_se([1.0, 2.0, 3.0]) == pytest.approx((2.0, 1 / R3, 3))
    m, se, n = mean_se([5.0])
    assert (m, n) == (5.0, 1) and np.isnan(se)
    assert mean_se([np.nan, 4.0, 6.0]) == pytest.approx((5.0, 1.0, 2))


def _seeds(**override):
    """Three seeds made to agree with every finding (the offsets D3 scaled per quantity); ``override``: a keyword of
    :func:`_synthetic_dataset` -> a function of (seed index k, offset d) giving its value for that seed."""
    seeds = []
    for k, d in enumerate(D3):
        kw = dict(factor=(0.98 + 0.1 * d, 1.0 + 0.1 * d, 1.02 + 0.1 * d, 1.0 + 0.1 * d),
                  at_001=(0.0, 0.0, 1e-6 if k == 1 else 0.0, 2e-6),
                  ratio=(1.0, 0.96 + 0.01 * d, 0.88 + 0.01 * d, 0.80 + 0.01 * d), over_theta=(0.995, 1.0, 1.005),
                  d50_at=(300 + 10 * d, 250, 230),
                  low_share=(0.615 + 0.01 * d, 0.62 + 0.01 * d, 0.625 + 0.01 * d, 0.62 + 0.01 * d),
                  efold_mm=(8.0 + 0.2 * d, 7.0 + 0.2 * d, 6.0 + 0.2 * d, 5.0 + 0.2 * d))
        kw.update({name: f(k, d) for name, f in override.items()})
        seeds.append(kw)
    return seeds


def _chi2(means, ses):
    """chi-square about the 1/SE^2-weighted mean, written out."""
    m, s = np.asarray(means, float), np.asarray(ses, float)
    w = 1 / s**2
    return float(np.sum((m - np.sum(w * m) / np.sum(w)) ** 2 * w))


O3 = np.array([0.995, 1.0, 1.005])  # over_theta of _seeds()


SE_RATIO = 0.01 / R3 * np.sqrt(np.sum(O3**2)) / 3  # SE of a sigma_phi's d50,t/d50,b averaged over the three Theta


def test_findings_decided_by_the_ensemble(tmp_path):
    """Three seeds made to agree: every verdict agrees, on the statistic it names, whose value is known by hand."""
    from scipy import stats

    from saltation.studies.paper.findings import findings_table, measure

    folder = _ensemble_summary(tmp_path / "agree", _seeds())
    rows = measure(folder)
    assert [r["agree"] for r in rows] == [True] * 5
    v = [r["values"] for r in rows]
    # 1. cell means Q_j f_i, SE Q_j 0.1 / sqrt(3) at every sigma_phi: chi2_j = 300 sum (f_i - 1)^2 = 0.24 per Theta
    assert v[0]["chi2"] == pytest.approx(0.72, rel=1e-9) and v[0]["dof"] == 9
    assert v[0]["p"] == pytest.approx(stats.chi2.sf(0.72, 9), rel=1e-9)
    se_lo, se_hi = (q * 0.1 / R3 / 2 for q in (1e-5, 8e-5))  # SE of the mean over 4 sigma_phi at 0.02 and 0.08
    assert v[0]["z_growth"] == pytest.approx(7e-5 / np.hypot(se_lo, se_hi), rel=1e-9) and v[0]["growth"] == \
        pytest.approx(8.0)
    assert rows[0]["measured"] == ("mean Q of the moving seeds over sigma_phi: chi2 = 0.7 for 9 dof (p = 1) about the "
                                   "weighted mean at each Theta = 0.02...0.08, a spread of 1% (coefficient of "
                                   "variation); Q grows 8.0x over that range (30.1 SE)")
    assert rows[0]["statistic"] == "chi-square over sigma_phi p = 1; growth with Theta 30.1 SE"
    # 2. d50,t/d50,b 1, 0.96, 0.88, 0.80 with SE 0 (sigma_phi = 0: all grains alike) and SE_RATIO
    assert v[1]["per_sigma"] == pytest.approx([1.0, 0.96, 0.88, 0.80], rel=1e-12)
    assert v[1]["per_sigma_se"] == pytest.approx([0.0, SE_RATIO, SE_RATIO, SE_RATIO], rel=1e-9, abs=1e-15)
    assert v[1]["z_rise"] == pytest.approx(-0.04 / SE_RATIO, rel=1e-9)  # the first step, from sigma_phi = 0
    assert v[1]["z_fall"] == pytest.approx(0.2 / SE_RATIO, rel=1e-9)
    d = D50B * 0.8 * O3
    assert v[1]["chi2"] == pytest.approx(_chi2(d, D50B * 0.01 * O3 / R3), rel=1e-9) and v[1]["dof"] == 2
    assert v[1]["p"] == pytest.approx(stats.chi2.sf(v[1]["chi2"], 2), rel=1e-9) and v[1]["p"] > 0.05
    assert rows[1]["statistic"] == (f"fall {0.2 / SE_RATIO:.1f} SE, largest rise {-0.04 / SE_RATIO:.1f} SE; "
                                    f"chi-square over Theta p = {v[1]['p']:.2g}")
    # 3. per seed: drop 50 + 10 d um over the first cm, change 20 um above: excess 30 um, SE 10 / sqrt(3)
    assert v[2]["excess"] == pytest.approx(30e-6, rel=1e-9) and v[2]["excess_se"] == pytest.approx(10e-6 / R3)
    assert v[2]["z"] == pytest.approx(3 * R3, rel=1e-9) and v[2]["n"] == 3
    assert rows[2]["measured"] == ("sigma_phi = 0.5, Theta = 0.04, 3 moving seeds: d50,t = 300 ± 6 um at the bed "
                                   "surface, 250 ± 0 um 1 cm above, 230 ± 0 um 3 cm above; the drop over the first "
                                   "cm exceeds the change from 1 to 3 cm by 30 ± 6 um (5.2 SE)")
    # 4. shares 0.615, 0.62, 0.625, 0.62, SE 0.01 / sqrt(3): chi2 = 2 * 0.005^2 / (0.01^2 / 3) = 1.5 for 3 dof;
    # e-folding heights 8, 7, 6, 5 mm, SE 0.2 / sqrt(3) mm: steps -1 mm, fall 3 mm, over 0.2 sqrt(2 / 3) mm
    assert v[3]["low"] == pytest.approx([0.615, 0.62, 0.625, 0.62], rel=1e-9)
    assert v[3]["chi2"] == pytest.approx(1.5, rel=1e-6) and v[3]["dof"] == 3
    assert v[3]["p"] == pytest.approx(stats.chi2.sf(1.5, 3), rel=1e-6)
    assert v[3]["fold"] == pytest.approx([8e-3, 7e-3, 6e-3, 5e-3], rel=1e-9)
    step = 0.2e-3 * np.sqrt(2 / 3)
    assert v[3]["z_rise"] == pytest.approx(-1e-3 / step, rel=1e-6) and v[3]["z_fall"] == pytest.approx(3e-3 / step)
    assert "e-folding height over 2-6 cm 8.0 ± 0.1, 7.0 ± 0.1, 6.0 ± 0.1, 5.0 ± 0.1 mm" in rows[3]["measured"]
    # 5. sigma_phi = 0.3 moves in one seed of three at Theta = 0.01: (0 + 1e-6 + 0) / 3, SE 1e-6 / 3
    assert rows[4]["measured"] == ("seeds that transport at Theta = 0.01: 0/3, 0/3, 1/3, 3/3 (sigma_phi = 0, 0.1, 0.3, "
                                   "0.5); in more than half of its seeds: sigma_phi = 0.5; steady Q, mean over all "
                                   "seeds ± SE: 0.00e+00 ± 0.00e+00, 0.00e+00 ± 0.00e+00, 3.33e-07 ± 3.33e-07, "
                                   "2.00e-06 ± 0.00e+00 m^2/s")
    assert rows[4]["statistic"] == "onset fractions 0/3, 0/3, 1/3, 3/3"
    lines = findings_table(folder).splitlines()
    assert len(lines) == 7 and all("| agree (" in line for line in lines[2:])
    # the verdicts. Q of each sample within +-10 % of the mean over the samples (two one-sided tests): each cell's
    # relative deviation f_i / 1.0 - 1 = -0.02, 0, +0.02, 0, the scatter of a seed about its cell 0.1 / f_i, pooled
    # with 2 dof a cell; three seeds cannot show it: the 90 % interval of the f = 1.02 sample reaches 10.5 %
    from scipy import stats as st

    f = np.array([0.98, 1.0, 1.02, 1.0])
    scatter = np.sqrt(np.mean((0.1 / f) ** 2))
    assert v[0]["scatter"] == pytest.approx(scatter, rel=1e-9) and v[0]["scatter_dof"] == 24
    se = scatter * np.sqrt(0.75**2 * 1.02**2 / 3 + np.sum(f[[0, 1, 3]] ** 2) / (16 * 3))
    assert v[0]["widest"] == pytest.approx(0.02 + st.t.ppf(0.95, 24) * se, rel=1e-9)
    assert rows[0]["verdict"] == "undecided" and v[0]["equivalence"] == {0.02: "undecided", 0.04: "undecided",
                                                                         0.08: "undecided"}
    assert [r["verdict"] for r in rows[1:3]] == ["holds", "holds"] and rows[3]["verdict"] == "undecided"
    # the onsets 0/3 ... 3/3 are undecided by their exact intervals (3/3: [0.29, 1])
    assert rows[4]["verdict"] == "undecided" and v[4]["intervals"][3] == pytest.approx([0.025 ** (1 / 3), 1.0])
    assert all("margin" in r and r["test"] for r in rows)


@pytest.mark.parametrize("override, finding, agree, check", [
    # Q differs over sigma_phi by 0.2 of its value, 3.5 SE: chi2_j = 300 * 0.08 = 24 per Theta
    ({"factor": lambda k, d: (0.8 + 0.1 * d, 1.0 + 0.1 * d, 1.2 + 0.1 * d, 1.0 + 0.1 * d)}, 0, False,
     lambda v: v["chi2"] == pytest.approx(72.0, rel=1e-9) and v["p"] < 1e-10),
    # sigma_phi = 0 moves at Theta = 0.02 in one seed of three only
    ({"off": lambda k, d: [(0.0, 0.02)] if k < 2 else []}, 0, False,
     lambda v: v["still"] == ["sigma_phi = 0 up to Theta = 0.02"]),
    # ... in two of three: a majority, and the two moving seeds enter the chi-square
    ({"off": lambda k, d: [(0.0, 0.02)] if k == 0 else []}, 0, True, lambda v: v["still"] == [] and v["dof"] == 9),
    # d50,t over Theta (0.95, 1, 1.05): 5 % against an SE of 0.6 %
    ({"over_theta": lambda k, d: (0.95, 1.0, 1.05)}, 1, False, lambda v: v["chi2"] == pytest.approx(
        _chi2(D50B * 0.8 * np.array([0.95, 1.0, 1.05]), D50B * 0.01 * np.array([0.95, 1.0, 1.05]) / R3), rel=1e-9)
     and v["p"] < 0.05),
    # d50,t/d50,b rises from sigma_phi = 0.1 to 0.3 by 0.01, 2.1 SE
    ({"ratio": lambda k, d: (1.0, 0.96 + 0.01 * d, 0.97 + 0.01 * d, 0.80 + 0.01 * d)}, 1, False,
     lambda v: v["z_rise"] == pytest.approx(0.01 / (SE_RATIO * np.sqrt(2)), rel=1e-9)),
    # ... by 0.005, 1.1 SE: within the noise
    ({"ratio": lambda k, d: (1.0, 0.96 + 0.01 * d, 0.965 + 0.01 * d, 0.80 + 0.01 * d)}, 1, True,
     lambda v: v["z_rise"] == pytest.approx(0.005 / (SE_RATIO * np.sqrt(2)), rel=1e-9)),
    # the near-bed drop of d50,t scatters over the seeds: excess 30 + 60 d um, 0.87 SE
    ({"d50_at": lambda k, d: (300 + 60 * d, 250, 230)}, 2, False,
     lambda v: v["z"] == pytest.approx(0.5 * R3, rel=1e-9)),
    # the lowest-2-cm shares 0.60 ... 0.66 differ by 3.5 SE: chi2 = 0.002 / (0.01^2 / 3) = 60
    ({"low_share": lambda k, d: (0.60 + 0.01 * d, 0.62 + 0.01 * d, 0.64 + 0.01 * d, 0.66 + 0.01 * d)}, 3, False,
     lambda v: v["chi2"] == pytest.approx(60.0, rel=1e-6)),
    # q(z) decays more slowly above 2 cm for larger sigma_phi
    ({"efold_mm": lambda k, d: (5.0 + 0.2 * d, 6.0 + 0.2 * d, 7.0 + 0.2 * d, 8.0 + 0.2 * d)}, 3, False,
     lambda v: v["z_fall"] == pytest.approx(-3e-3 / (0.2e-3 * np.sqrt(2 / 3)), rel=1e-6)),
    # sigma_phi = 0.3 moves at Theta = 0.01 in two seeds of three
    ({"at_001": lambda k, d: (0.0, 0.0, 1e-6 if k else 0.0, 2e-6)}, 4, False,
     lambda v: v["fraction"] == pytest.approx([0, 0, 2 / 3, 1]) and v["transporting"] == ["0.3", "0.5"]),
    # sigma_phi = 0.5 moves at Theta = 0.01 in one seed of three
    ({"at_001": lambda k, d: (0.0, 0.0, 0.0, 2e-6 if k == 0 else 0.0)}, 4, False,
     lambda v: v["fraction"] == pytest.approx([0, 0, 0, 1 / 3]) and v["transporting"] == []),
])
def test_an_ensemble_finding_decided_by_its_statistic(tmp_path, override, finding, agree, check):
    """One change to the agreeing seeds: the finding it concerns agrees or not (the others agree), and the statistic
    that decided has the value known by hand."""
    from saltation.studies.paper.findings import measure

    rows = measure(_ensemble_summary(tmp_path / "one-change", _seeds(**override)))
    assert [r["agree"] for r in rows] == [agree if i == finding else True for i in range(5)]
    assert check(rows[finding]["values"]), rows[finding]["values"]


def test_the_ensemble_decides_where_one_seed_would_not(tmp_path):
    """Q differing over sigma_phi by 20 % (coefficient of variation 14 %) passes the single-seed tolerance (20 %) in
    every seed alone, but not the ensemble: the differences are 3.5 standard errors. A near-bed drop of d50,t that
    one seed shows clearly (excess 90 um) is not shown by three whose excesses are -30, 30 and 90 um."""
    from saltation.studies.paper.findings import measure

    seeds = _seeds(factor=lambda k, d: (0.8 + 0.1 * d, 1.0 + 0.1 * d, 1.2 + 0.1 * d, 1.0 + 0.1 * d),
                   d50_at=lambda k, d: (300 + 60 * d, 250, 230))
    alone = measure(_synthetic_summary(tmp_path / "seed3", **seeds[2]))
    assert alone[0]["agree"] and alone[0]["values"]["cv"] < 0.2 and "spread over sigma_phi (< 20 %)" in alone[0]["why"]
    assert alone[2]["agree"] and alone[2]["values"]["excess"] == pytest.approx(90e-6)
    together = measure(_ensemble_summary(tmp_path / "three", seeds))
    assert not together[0]["agree"] and together[0]["values"]["p"] < 0.05
    assert not together[2]["agree"] and together[2]["values"]["z"] < 2


def test_summaries_combine_along_seed(tmp_path):
    """A main summary (seeds 1-3, every cell) and an onset one (seeds 4, 5 on sigma_phi <= 0.1, Theta <= 0.02) join
    into one along seed: the onset cells get five seeds, the others keep three; an overlapping member must be the
    same run; summaries of campaigns with other settings, or without a seed, are refused."""
    from saltation.studies.paper.statistics import combine, onset
    from saltation.campaign.sources import open_summaries
    from saltation.studies.paper.findings import measure
    from saltation.cli import main

    main_ds = _ensemble_dataset(_seeds(), campaign="main")
    cells = dict(sigma_phi=[0.0, 0.1], shields=[0.01, 0.02])
    extra = _ensemble_dataset([dict(at_001=(0.0, 1e-6, 0.0, 2e-6)), dict(at_001=(0.0, 2e-6, 0.0, 2e-6))],
                              seeds=[4, 5], campaign="onset").sel(**cells)
    both = combine([main_ds, extra])
    assert both["seed"].values.tolist() == [1, 2, 3, 4, 5] and both.attrs["combined_from"] == "main, onset"
    assert both["run_complete"].sum().item() == 16 * 3 + 4 * 2 and both.attrs["members_complete"] == 56
    on = onset(both)
    # sigma_phi = 0.1 at Theta = 0.01: still in seeds 1-3, moving in 4 and 5: 2/5; (0.5, 0.04): three seeds
    assert int(on["seeds_complete"].sel(sigma_phi=0.1, shields=0.01)) == 5
    assert float(on["onset_fraction"].sel(sigma_phi=0.1, shields=0.01)) == pytest.approx(0.4)
    assert int(on["seeds_complete"].sel(sigma_phi=0.5, shields=0.04)) == 3
    steady = dict(sigma_phi=0.1, shields=0.01, window="steady")
    assert float(both["total_flux_moving_mean"].sel(**steady)) == pytest.approx(1.5e-6, rel=1e-12)
    assert float(both["total_flux_moving_se"].sel(**steady)) == pytest.approx(0.5e-6, rel=1e-12)
    assert str(both["run_digest"].sel(sigma_phi=0.5, shields=0.04, seed=4).item()) == ""
    assert np.isnan(both["total_flux"].sel(sigma_phi=0.5, shields=0.04, seed=4).values).all()
    # from files, as the commands read them
    a = _write(main_ds, tmp_path / "main")
    b = tmp_path / "onset"
    b.mkdir()
    extra.to_netcdf(b / "summary.nc", encoding={"window": {"dtype": str}, "run_digest": {"dtype": str}})
    assert float(open_summaries([a, b])["onset_fraction"].sel(sigma_phi=0.1, shields=0.01)) == pytest.approx(0.4)
    assert measure([a, b])[4]["statistic"] == "onset fractions 0/5, 2/5, 1/3, 3/3"
    # the same member twice (same digest) counts once; another run under the same seed is refused
    again = main_ds.sel(seed=[3])
    assert int(onset(combine([main_ds, again]))["seeds_complete"].max()) == 3
    clash = again.copy()
    clash["run_digest"] = clash["run_digest"].str.replace("k3", "other")
    with pytest.raises(SceneError, match="same run"):
        combine([main_ds, clash])
    other = _ensemble_dataset(_seeds(), seeds=[7, 8, 9], campaign="other", action="stop")
    with pytest.raises(SceneError, match=r"base scene and \[set\]"):
        combine([main_ds, other])
    with pytest.raises(SceneError, match="seed coordinate"):
        combine([main_ds, _synthetic_dataset()])
    assert main(["campaign", "findings", str(a), str(b)]) == 0


def test_sensitivity_compares_each_variant_with_the_reference_in_se_units():
    """studies.paper.sensitivity: the flux difference and its two-sample SE computed here by hand; Fisher's exact test
    of the onset fractions; equal values without spread are 'equal', one seed a side gives no verdict."""
    from scipy.stats import fisher_exact

    from saltation.studies.paper.sensitivity import compare, sensitivity_table

    q = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],          # reference: no seed moves
                  [0.02, 0.03, 0.025, 0.028, 0.031]])  # variant: every seed moves
    ds = xr.Dataset({"scaled_flux": (("variant", "seed", "window"), q[..., None]),
                     "mass_flux": (("variant", "seed", "window"), q[..., None]),
                     "d50_transport": (("variant", "seed", "window"), np.where(q > 0, 2.5e-4, np.nan)[..., None]),
                     "run_complete": (("variant", "seed"), np.ones((2, 5)))},
                    coords={"variant": ["ref", "var"], "seed": [1, 2, 3, 4, 5], "window": ["steady"]})
    (row,) = compare(ds)
    assert row["onset_ref"] == (0, 5) and row["onset_var"] == (5, 5)
    assert row["onset_p"] == pytest.approx(fisher_exact([[0, 5], [5, 0]]).pvalue) and row["onset_moves"]
    se = q[1].std(ddof=1) / np.sqrt(5)
    assert row["flux_diff"] == pytest.approx(q[1].mean()) and row["flux_se"] == pytest.approx(se)
    assert row["flux_z"] == pytest.approx(q[1].mean() / se) and row["flux_moves"]
    assert row["d50_moves"] is None  # no moving seed in the reference: no d50,t there
    table = sensitivity_table(ds)
    assert "**moves**" in table and "var" in table
    head, rule, body = table.splitlines()[:3]  # one cell per column in every row, as a table needs
    assert head.count("|") == rule.count("|") == body.count("|") == 8 and "|  |" not in head
    same = ds.copy()
    same["mass_flux"][:] = 0.0
    same["scaled_flux"][:] = 0.0
    (row,) = compare(same)
    assert row["flux_moves"] is False and row["onset_p"] == 1.0 and not row["onset_moves"]


def test_straight_line_fit_recovers_slope_and_threshold():
    """Points on Q* = a (Theta - Theta_t) give a and Theta_t back; their SEs are those of an independent
    weighted least-squares computation (numpy's polyfit with the unscaled covariance, propagated to
    Theta_t = -b / a by the delta method)."""
    from saltation.studies.paper.flux_level import fit_line

    theta = np.array([0.02, 0.03, 0.04, 0.05, 0.06, 0.07])
    a, t0 = 0.62, 0.0045
    se = np.array([1.0, 0.8, 1.2, 1.5, 0.9, 2.0]) * 1e-3
    res = fit_line(theta, a * (theta - t0), se)
    assert res["slope"] == pytest.approx(a, rel=1e-9)
    assert res["threshold"] == pytest.approx(t0, rel=1e-7)
    assert res["chi2_dof"] == pytest.approx(0.0, abs=1e-12)
    (p1, p0), cov = np.polyfit(theta, a * (theta - t0), 1, w=1.0 / se, cov="unscaled")
    grad = np.array([p0 / p1**2, -1.0 / p1])  # d(-p0/p1)/d(p1, p0)
    assert res["slope_se"] == pytest.approx(np.sqrt(cov[0, 0]), rel=1e-6)
    assert res["threshold_se"] == pytest.approx(np.sqrt(grad @ cov @ grad), rel=1e-6)
    assert np.isnan(fit_line(theta[:2], theta[:2], se[:2])["slope"])  # two points do not make a fit with SEs


def test_the_wind_tunnel_data_scaled_by_hand():
    """Theta and Q* of one data point (u* = 0.4928 m/s, 31.62 g/m/s, d = 242 um), computed here from
    Eq. 16 and the Fig. 4 scaling, for the two densities in use for the data."""
    from saltation.studies.paper.flux_level import reference_scaled

    d, g, rho_f = 242e-6, 9.81, 1.225
    for rho_p in (2650.0, 2500.0):
        theta, q, se = reference_scaled(rho_p)
        i = int(np.argmin(np.abs(theta - rho_f * 0.4928**2 / ((rho_p - rho_f) * g * d))))
        assert theta[i] == pytest.approx(rho_f * 0.4928**2 / ((rho_p - rho_f) * g * d), rel=1e-12)
        assert q[i] == pytest.approx(31.62e-3 / rho_p / (d * np.sqrt((rho_p / rho_f - 1) * g * d)), rel=1e-12)
        assert 0.05 * q[i] < se[i] < 0.5 * q[i]  # 5 % on Q plus the shift of a 10 % error in Theta


def test_flux_level_pools_the_moving_runs_and_measures_the_near_bed_share(tmp_path, capsys):
    """On the synthetic 3-seed summary: the pooled Q* per Theta is the mean over every (sigma_phi, seed) that
    transports, the data are interpolated to that Theta, and the share of Q within 1 mm of the bed surface is
    that of the tent of :func:`_synthetic_dataset` (q rises linearly from the node 0.75 mm above the bed
    surface to its peak 9 nodes higher: the integral from 0.75 to 1 mm is peak * 0.25^2 / 18 mm)."""
    from saltation.studies.paper.flux_level import flux_level, reference_scaled
    from saltation.cli import main

    per_seed = [dict(factor=(0.9, 1.0, 1.1, 1.0)), dict(factor=(0.8, 1.0, 1.2, 1.1)),
                dict(factor=(1.0, 0.9, 1.0, 1.2), off=((0.0, 0.02),))]
    folder = _ensemble_summary(tmp_path / "ens", per_seed)
    res = flux_level(folder)
    rows = {r["shields"]: r for r in res["rows"]}
    th, qd, _ = reference_scaled()
    for j, t in enumerate(THETAS[1:]):
        f = [k["factor"][i] for k in per_seed for i in range(len(SIGMAS))]
        if t == 0.02:
            f = f[:8] + f[9:]  # sigma_phi = 0 of seed 3 does not transport
        expect = np.array(f) * Q_OF_THETA[j] / SCALE
        r = rows[t]
        assert r["n"] == expect.size and r["runs"] == 12
        assert r["model"] == pytest.approx(expect.mean(), rel=1e-9)
        assert r["model_se"] == pytest.approx(expect.std(ddof=1) / np.sqrt(expect.size), rel=1e-9)
        if th[0] <= t <= th[-1]:
            assert r["data"] == pytest.approx(np.interp(t, th, qd), rel=1e-12)
            assert r["ratio"] == pytest.approx(r["model"] / r["data"], rel=1e-12)
        else:
            assert np.isnan(r["data"]) and np.isnan(r["z"])
        peak = 1.0 / (0.5 * 19e-3)
        tent = peak * (0.25e-3) ** 2 / (2 * 9e-3)
        low = [0.60, 0.62, 0.64, 0.66] * 3
        share = np.mean(low[:8] + low[9:] if t == 0.02 else low) * tent
        assert r["near_bed_share"] == pytest.approx(share, rel=1e-9)
    assert rows[0.01]["n"] == 3  # only sigma_phi = 0.5 moves at Theta = 0.01, in every seed
    assert res["model_fit"]["n"] == 3  # Theta = 0.01: three equal values, no usable SE
    assert main(["campaign", "flux-level", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "| 0.04 | 12/12 |" in out and "| model - data |" in out


def test_a_shields_number_without_moving_runs_has_no_near_bed_share(monkeypatch):
    """A Theta at which no run transports has no share of Q near the bed: the table prints a bare dash there, and the
    share with its unit where runs move."""
    from saltation.studies.paper import flux_level as fl

    nan = float("nan")
    fit = {"slope": 0.6, "slope_se": 0.01, "threshold": 0.003, "threshold_se": 0.001, "chi2_dof": 1.0, "n": 2}
    rows = [dict(shields=0.01, n=0, runs=3, model=nan, model_se=nan, data=nan, data_se=nan, ratio=nan,
                 ratio_se=nan, z=nan, near_bed_share=nan, near_bed_share_se=nan),
            dict(shields=0.04, n=3, runs=3, model=0.02, model_se=0.001, data=0.018, data_se=0.002, ratio=1.1,
                 ratio_se=0.1, z=1.0, near_bed_share=0.13, near_bed_share_se=0.002)]
    monkeypatch.setattr(fl, "flux_level", lambda *a, **k: dict(window="steady", near_bed=1e-3, rows=rows,
                                                               model_fit=fit, data_fit=fit))
    out = fl.flux_level_table("unused")
    assert "| 0.01 | 0/3 | — | — | — | — | — |" in out and "— %" not in out
    assert "| 13.0 ± 0.2 % |" in out


def test_the_tables_give_d50t_over_d50b_beside_the_one_speed_value_of_each_bed():
    """The ratio table: d50,t / d50,b over the moving seeds; the last column Eq. 15 with Q_i = d_i^2 (one speed)
    over the bed's mobile grains, recomputed here by sorting, divided by d50,b; without grains in the summary, —."""
    from saltation.studies.paper.tables import ensemble_tables, uniform_speed_ratio

    per_seed = [dict(factor=(0.9, 1.0, 1.1, 1.0)), dict(factor=(0.8, 1.0, 1.2, 1.1))]
    ds = _ensemble_dataset(per_seed)
    rng = np.random.default_rng(5)
    d = np.full((len(SIGMAS), len(THETAS), 2, 12), np.nan)
    fixed = np.zeros_like(d)
    grains = {s: D50B * 2.0 ** rng.normal(0, max(s, 1e-9), 10) for s in SIGMAS}
    for i, s in enumerate(SIGMAS):
        d[i, :, 0, :10] = grains[s]
        d[i, :, 0, 10:] = D50B  # two fixed grains, left out
        fixed[i, :, 0, 10:] = 1
    ds["grain_diameter"] = (("sigma_phi", "shields", "seed", "grain"), d)
    ds["grain_fixed"] = (("sigma_phi", "shields", "seed", "grain"), fixed)
    one = uniform_speed_ratio(ds)
    for s in SIGMAS:
        g = np.sort(grains[s])
        c = np.cumsum(g ** 2)
        expect = g[np.argmax(c >= 0.5 * c[-1])] / D50B
        assert one[s] == f"{expect:.3f} (1)"
    text = ensemble_tables(ds)
    assert "| one speed |" in text and f"| {one[0.5]} |" in text
    assert set(uniform_speed_ratio(ds.drop_vars(["grain_diameter", "grain_fixed"])).values()) == {"—"}
    # the grains of seed 2 too (a summary built beside the outputs, runs/): not used, a clone has seed 1's alone
    d[:, :, 1, :10] = D50B * 0.5
    ds["grain_diameter"] = (("sigma_phi", "shields", "seed", "grain"), d)
    assert uniform_speed_ratio(ds) == one


def test_each_rendering_of_the_wind_tunnel_data_scaled_by_hand():
    """The table quoted with rho_p = 2500, rho_f = 1.2365 kg/m^3: its first row (u* = 0.24 m/s, 5.25 g/m/s), scaled
    here by Eq. 16 and Q* = Q / (rho_p d sqrt((s - 1) g d)), gives the Theta and Q* quoted with it to their three
    digits; the other rows' quoted scaled values lie 0-5 % above the scaled rounded (u*, Q) (what the data file
    says); a scaled source is read as it is; the digitised source takes the density it is given."""
    from saltation.studies.paper.reference import FLUX_SOURCES, scaled_source, source_density

    d, g = 242e-6, 9.81
    rp, rf = 2500.0, 1.2365
    th, q = scaled_source("creyssels2009-table")
    assert th[0] == pytest.approx(rf * 0.24**2 / ((rp - rf) * g * d), rel=1e-12)
    assert q[0] == pytest.approx(5.25e-3 / rp / (d * np.sqrt((rp / rf - 1) * g * d)), rel=1e-12)
    assert round(th[0], 3) == 0.012 and round(q[0], 5) == 0.00396
    th_q, q_q = scaled_source("creyssels2009-table-scaled")
    assert list(th_q) == [0.012, 0.022, 0.035, 0.05, 0.068, 0.098]
    assert np.all(th_q / th >= 0.999) and np.all(th_q / th < 1.05)
    assert np.all(q_q / q > 0.999) and np.all(q_q / q < 1.03)
    th_s, q_s = scaled_source("creyssels2009-scaled")
    assert th_s[0] == 0.01 and q_s[-1] == 0.06
    th_d, q_d = scaled_source("creyssels2009-digitised", rho_p=2650.0)
    assert th_d[3] == pytest.approx(1.225 * 0.4928**2 / ((2650 - 1.225) * g * d), rel=1e-12)
    assert source_density("creyssels2009-table") == 2500.0 and source_density("creyssels2009-scaled") is None
    assert source_density("creyssels2009-digitised") == 2650.0 and len(FLUX_SOURCES) == 4
    with pytest.raises(SceneError, match="flux source"):
        scaled_source("bagnold1941")


def test_the_flux_level_per_source_is_the_geometric_mean_of_the_ratios(tmp_path, capsys):
    """On the synthetic 3-seed summary: per source, the level is exp(mean log(model / data)) over the Shields
    numbers inside the data's range with at least 3 moving runs, recomputed here from the factors that made the
    summary; sigma_phi = 0.5 alone takes that sample's seeds only; against the paper's own points, a point is the
    mean of the moving seeds over the paper's value."""
    from saltation.studies.paper.flux_sources import levels_by_source, paper_points_comparison
    from saltation.studies.paper.reference import paper_fig4_points, scaled_source
    from saltation.cli import main

    per_seed = [dict(factor=(0.9, 1.0, 1.1, 1.0)), dict(factor=(0.8, 1.0, 1.2, 1.1)),
                dict(factor=(1.0, 0.9, 1.0, 1.2), off=((0.0, 0.02),))]
    folder = _ensemble_summary(tmp_path / "ens", per_seed)
    rows = {r["source"]: r for r in levels_by_source(folder)}
    for name, r in rows.items():
        th, qd = scaled_source(name)
        logs, logs_wide = [], []
        if th[0] <= 0.01:  # only sigma_phi = 0.5 moves at 0.01: Q = 2e-6 m^2/s in each of its 3 seeds
            logs.append(np.log(2e-6 / SCALE / np.interp(0.01, th, qd)))
            logs_wide.append(logs[-1])
        for j, t in enumerate(THETAS[1:]):
            if not th[0] <= t <= th[-1]:
                continue
            f = [k["factor"][i] for k in per_seed for i in range(len(SIGMAS))]
            if t == 0.02:
                f = f[:8] + f[9:]
            logs.append(np.log(np.mean(f) * Q_OF_THETA[j] / SCALE / np.interp(t, th, qd)))
            wide = [k["factor"][3] for k in per_seed]
            logs_wide.append(np.log(np.mean(wide) * Q_OF_THETA[j] / SCALE / np.interp(t, th, qd)))
        # Theta = 0.02, 0.04, 0.08 (inside every source's range) and, in the scaled source's, 0.01
        assert len(r["pooled"]["points"]) == len(logs) == (4 if th[0] <= 0.01 else 3)
        assert r["pooled"]["level"] == pytest.approx(np.exp(np.mean(logs)), rel=1e-9)
        assert r["wide"]["level"] == pytest.approx(np.exp(np.mean(logs_wide)), rel=1e-9)
        # the delta method by hand: SE(log level) = sqrt(sum (SE_i / Q*_i)^2) / k, over the points of the level
        pts = r["pooled"]["points"]
        rel = np.array([p_[2] / p_[1] for p_ in pts])
        assert r["pooled"]["level_se"] == pytest.approx(r["pooled"]["level"] * np.sqrt(np.sum(rel**2)) / len(pts),
                                                        rel=1e-12)
    cmp = paper_points_comparison(folder)
    paper = paper_fig4_points()
    s, t = 0.5, 0.04
    qp = float(paper[s][1][list(paper[s][0]).index(t)])
    wide = np.array([k["factor"][3] for k in per_seed]) * Q_OF_THETA[1] / SCALE
    pt = next(p for p in cmp["samples"][s]["points"] if p[0] == t)
    assert pt[1] == pytest.approx(wide.mean(), rel=1e-9) and pt[3] == pytest.approx(wide.std(ddof=1), rel=1e-9)
    assert pt[6] == pytest.approx(wide.mean() / qp, rel=1e-9) and pt[4] == 3
    # the level over all points: the geometric mean of every (sample, Theta) ratio, each recomputed here
    ratios = []
    for s_, (ths, qps) in paper.items():
        i = SIGMAS.index(s_) if s_ in SIGMAS else None
        for t_, qp_ in zip(ths, qps):
            if i is None or t_ not in THETAS:
                continue
            if t_ == 0.01:  # only sigma_phi = 0.5 moves there, Q = 2e-6 m^2/s in each seed
                vals = [2e-6 / SCALE] * len(per_seed) if s_ == 0.5 else []
            else:
                j = THETAS[1:].index(t_)
                vals = [k["factor"][i] * Q_OF_THETA[j] / SCALE for k in per_seed
                        if (s_, t_) not in k.get("off", ())]
            if len(vals) >= 2:
                ratios.append(np.mean(vals) / qp_)
    assert cmp["n"] == len(ratios) and cmp["level"] == pytest.approx(np.exp(np.mean(np.log(ratios))), rel=1e-9)
    assert 0.1 in cmp["samples"] and all(p[0] == 0.04 for p in cmp["samples"][0.1]["points"])  # 0.02 not digitised
    assert main(["campaign", "flux-sources", str(folder)]) == 0
    out = capsys.readouterr().out
    assert "| creyssels2009-table |" in out and "| all |" in out


def test_height_bins_weight_the_node_medians_by_the_flux():
    """Nodes every 1 mm from 0.5 mm below the bed: a 2.5 mm bin holds the nodes inside it, its d50,t is the
    q-weighted mean of theirs (a node without flux or without a median does not count), its q their mean."""
    from saltation.studies.paper.height_profiles import bin_profile

    zb = 0.0105
    z = zb - 0.0005 + np.arange(60) * 1e-3
    q = np.ones(60)
    q[1] = 3.0  # h = 0.5 mm
    d = np.full(60, 200e-6)
    d[1], d[2] = 300e-6, np.nan  # h = 0.5 mm (weight 3), 1.5 mm (no median); 2.5 mm falls in the next bin
    h, qb, db = bin_profile(z, zb, q, d)
    assert h[0] == pytest.approx(1.25e-3) and h.size == 20
    assert qb[0] == pytest.approx((3.0 + 1.0) / 2)  # nodes at 0.5 and 1.5 mm
    assert db[0] == pytest.approx(300e-6)  # the node at 1.5 mm has no median: only the 0.5 mm one counts
    assert db[1] == pytest.approx(200e-6) and qb[1] == pytest.approx(1.0)


def test_resolved_height_is_the_top_of_the_bins_below_the_limit_from_the_bed_up():
    """Bins 2.5 mm wide: relative SEs 1 %, 4 %, 6 %, 2 %: resolved up to 5 mm (the third bin breaks the run, the
    fourth does not count); a bin without a value (NaN) breaks it too; all below: the top of the range."""
    from saltation.studies.paper.height_profiles import BIN, resolved_height

    h = (np.arange(4) + 0.5) * BIN
    d = np.full(4, 200e-6)
    assert resolved_height(h, d, d * np.array([0.01, 0.04, 0.06, 0.02])) == pytest.approx(2 * BIN)
    assert resolved_height(h, d, d * np.array([0.01, np.nan, 0.01, 0.01])) == pytest.approx(BIN)
    assert resolved_height(h, d, d * 0.049) == pytest.approx(4 * BIN)
    assert resolved_height(h, d, d * np.array([0.05, 0.01, 0.01, 0.01])) == 0.0


def _seeded_profiles(shape, n=6, noise=2e-6, seed=3):
    from saltation.studies.paper.height_profiles import BIN, TOP

    h = np.arange(BIN / 2, TOP, BIN)
    rng = np.random.default_rng(seed)
    return h, np.array([shape(h) + rng.normal(0.0, noise, h.size) for _ in range(n)])


def test_minimum_found_where_the_profile_has_one():
    """d50,t falling to a minimum at 2 cm and rising again (a parabola above an exponential near-bed drop), and a
    V-shaped minimum at 1 cm, with seed noise of 2 um: the test finds each within one bin, rise and fall beyond
    Student's critical value."""
    from saltation.studies.paper.height_profiles import BIN, minimum_test

    h, p = _seeded_profiles(lambda h: 130e-6 + 60e-6 * np.exp(-h / 2e-3) + 0.05 * (h - 0.02) ** 2)
    t = minimum_test(h, p)
    assert t["minimum"], t["why"]
    assert t["h_min"] == pytest.approx(0.02, abs=BIN * 1.01)
    assert t["t_rise"] >= t["critical_t"] and t["t_fall"] >= t["critical_t"] and t["t_slope"] >= 2
    h, p = _seeded_profiles(lambda h: 130e-6 + 2e-3 * np.abs(h - 0.01), n=5)
    t = minimum_test(h, p)
    assert t["minimum"], t["why"]
    assert t["h_min"] == pytest.approx(0.01, abs=BIN * 1.01)
    assert t["critical_t"] == pytest.approx(2.776, abs=1e-3)  # Student's t_0.975 with 4 degrees of freedom


def test_no_minimum_for_a_profile_that_only_flattens():
    """d50,t falling exponentially to a constant (the paper's Fig. 7): no minimum, with or without noise; and over
    400 ensembles of 3 seeds with 2 um noise on a steep near-bed drop that then goes flat, a minimum is called in
    at most 6 % of them (the test is one-sided at 2.5 %, its height chosen leaving the tested seed out; the
    binomial spread of the rate at 2.5 % over 400 trials is 0.8 %)."""
    from saltation.studies.paper.height_profiles import minimum_test

    h, p = _seeded_profiles(lambda h: 130e-6 + 60e-6 * np.exp(-h / 8e-3))
    t = minimum_test(h, p)
    assert not t["minimum"]
    assert t["t_slope"] < 2
    h, p = _seeded_profiles(lambda h: 130e-6 + 60e-6 * np.exp(-h / 8e-3), noise=0.0)
    assert not minimum_test(h, p)["minimum"]
    calls = [minimum_test(*_seeded_profiles(lambda h: 130e-6 + 60e-6 * np.exp(-h / 2e-3), n=3, seed=k))["minimum"]
             for k in range(400)]
    assert np.mean(calls) <= 0.06


def test_d50_profile_cli_on_an_ensemble(tmp_path, capsys):
    """The synthetic summary's d50,t(z) is 300, 250 and 230 um flat around 0, 1 and 3 cm above the bed: per cell
    a row, the bins' d50,t within the steps it was made with, no minimum (it only falls), and a figure."""
    from saltation.studies.paper.height_profiles import cell_profiles
    from saltation.cli import main

    folder = _ensemble_summary(tmp_path / "ens", [{}, {}, {}])
    rows = cell_profiles(folder)
    assert len(rows) == len(SIGMAS) * len(THETAS)
    r = next(r for r in rows if r["cell"] == {"sigma_phi": 0.5, "shields": 0.04})
    assert r["n"] == 3
    assert np.nanmax(r["d50"]) <= 300e-6 + 1e-12 and np.nanmin(r["d50"]) >= 230e-6 - 1e-12
    assert r["d50"][-1] == pytest.approx(230e-6)
    assert not r["test"]["minimum"]
    layers = r["layers"]  # d50,t is 230 um everywhere above 3.05 cm, between 230 and 250 um from 1 to 3 cm
    assert layers[(0.03, 0.05)][0] == pytest.approx(230e-6) and layers[(0.03, 0.05)][2] == 3
    assert 230e-6 < layers[(0.01, 0.03)][0] < 250e-6
    fig = tmp_path / "profiles.png"
    assert main(["campaign", "d50-profile", str(folder), "--figure", str(fig)]) == 0
    out = capsys.readouterr().out
    assert "| sigma_phi = 0.5, shields = 0.04 | 3/3 |" in out and fig.stat().st_size > 10_000


def test_combining_a_summary_of_light_records_keeps_the_variables_it_lacks():
    """A summary made from light records has no variables over grains; combined with one that has them, in either
    order, the variable is kept, with its values for the seeds that had it and NaN for the others."""
    from saltation.studies.paper.statistics import combine

    full = _ensemble_dataset([{}, {}], seeds=[1, 2])
    x = np.arange(full.sizes["sigma_phi"] * full.sizes["shields"] * 2 * 5, dtype=float).reshape(
        full.sizes["sigma_phi"], full.sizes["shields"], 2, 5)
    full["bed_x"] = (("sigma_phi", "shields", "seed", "grain"), x)
    light = _ensemble_dataset([{}, {}], seeds=[4, 5])
    for parts in ([full, light], [light, full]):
        both = combine(parts)
        assert both["seed"].values.tolist() == [1, 2, 4, 5]
        bx = both["bed_x"].transpose("sigma_phi", "shields", "seed", "grain").values
        assert np.array_equal(bx[:, :, :2], x) and np.isnan(bx[:, :, 2:]).all()


def test_d50_profile_reports_the_flux_profile_shape(tmp_path):
    """The synthetic q(z) above 2 cm is (1 - low_share) Q / L exp(-(h - 2 cm) / L) from 2.1 cm up: its share of Q
    above 2 cm is 1 - low_share less the slice from 2 to 2.1 cm (q linear between the nodes there: zero at the node
    below 2.1 cm), its e-folding height L."""
    from saltation.studies.paper.height_profiles import cell_profiles

    folder = _ensemble_summary(tmp_path / "ens", [{}, {}, {}])
    r = next(r for r in cell_profiles(folder) if r["cell"] == {"sigma_phi": 0.5, "shields": 0.04})
    share, se, n = r["share_above"]
    h = Z - ZB
    shape = np.where(h >= 0.021, 0.34 / 5e-3 * np.exp(-(h - 0.02) / 5e-3), 0.0)
    above = h > 0.02
    zz = np.concatenate([[0.02], h[above]])
    qq = np.concatenate([[np.interp(0.02, h, shape)], shape[above]])
    assert n == 3 and share == pytest.approx(np.trapezoid(qq, zz), rel=1e-9)
    assert r["efold"][0] == pytest.approx(5e-3, rel=1e-9)


def test_the_onset_verdict_is_decided_by_exact_intervals(tmp_path):
    """Eight seeds: sigma_phi = 0.5 moves in all 8 at Theta = 0.01 (exact 95 % interval [0.631, 1]), the others in
    none ([0, 0.369]): the finding holds; with sigma_phi = 0.3 moving in 4 of 8 ([0.157, 0.843]) it is undecided,
    and with it moving in all 8 it fails."""
    from saltation.studies.paper.findings import measure

    def seeds(moves_03):
        return [dict(_seeds()[k % 3], at_001=(0.0, 0.0, 1e-6 if k < moves_03 else 0.0, 2e-6)) for k in range(8)]

    verdicts = []
    for moves_03 in (0, 4, 8):
        rows = measure(_ensemble_summary(tmp_path / f"eight-{moves_03}", seeds(moves_03)))
        verdicts.append(rows[4]["verdict"])
        if moves_03 == 0:
            assert rows[4]["values"]["intervals"][3] == pytest.approx([0.025 ** (1 / 8), 1.0], rel=1e-6)
            assert rows[4]["values"]["intervals"][0] == pytest.approx([0.0, 1 - 0.025 ** (1 / 8)], rel=1e-6)
    assert verdicts == ["holds", "undecided", "fails"]


def test_the_theta_dependence_of_d50t_is_tested_paired_by_seed(tmp_path):
    """F2's "hardly depends on Theta" at sigma_phi = 0.5, seed by seed (the same bed at every Theta): each seed's
    d50,t at a Theta over its own mean over Theta. The agreeing seeds vary by -0.5, 0, +0.5 % over Theta (inside
    +-5 %: holds); with 0.85, 1.00, 1.15 the same in every seed the deviations are -+15 %: wholly outside, fails;
    with a seed-to-seed spread of the trend (0.97 + 0.06 d at the first Theta) the paired interval straddles the
    margin: undecided, with the seeds that would decide it."""
    from saltation.studies.paper.findings import measure

    rows = measure(_ensemble_summary(tmp_path / "agree", _seeds()))
    assert rows[1]["verdict"] == "holds" and "paired over the 3 seeds" in rows[1]["test"]
    rows = measure(_ensemble_summary(tmp_path / "steep", _seeds(over_theta=lambda k, d: (0.85, 1.0, 1.15))))
    assert rows[1]["verdict"] == "fails"
    rows = measure(_ensemble_summary(tmp_path / "spread", _seeds(over_theta=lambda k, d: (0.97 + 0.06 * d, 1.0,
                                                                                          1.0))))
    assert rows[1]["verdict"] == "undecided" and rows[1]["seeds_to_decide"] is not None


def test_the_onset_table_gives_each_fraction_its_exact_interval(tmp_path):
    """The tables add, beside the onset fractions, each with its exact 95 % interval: 1 of 3 seeds is [0.0084,
    0.9057] (scipy's Clopper-Pearson; 1 - 0.975^(1/3) = 0.0084 by hand), 3 of 3 is [0.025^(1/3), 1] = [0.29, 1]."""
    from saltation.studies.paper.tables import ensemble_tables

    folder = _ensemble_summary(tmp_path / "agree", _seeds())
    from saltation.campaign.sources import open_summaries

    text = ensemble_tables(open_summaries(folder))
    assert 1 - 0.975 ** (1 / 3) == pytest.approx(0.0084, abs=5e-5)
    part = text.split("Clopper-Pearson")[1].split("Steady flux")[0]
    assert "| 0.3 | 1/3 [0.01, 0.91] |" in part and "| 0.5 | 3/3 [0.29, 1.00] |" in part
