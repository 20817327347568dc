"""Ignition and cessation thresholds (studies/paper/thresholds.py): intervals by hand, on synthetic summaries."""

import math

import numpy as np
import pytest
import xarray as xr

from saltation.studies.paper.thresholds import (bed_ignition, cessation, continuation_history, ignition,
                                                ignition_against, ignition_against_table, run_cessation,
                                                step_levels, threshold_table)


def test_a_beds_ignition_is_the_interval_between_its_last_still_and_first_moving_theta():
    assert bed_ignition([0.04, 0.01, 0.03, 0.02], [True, False, True, False])["midpoint"] == pytest.approx(0.025)
    below = bed_ignition([0.01, 0.02], [True, True])
    assert below["censored"] == "below" and below["high"] == 0.01 and math.isnan(below["midpoint"])
    above = bed_ignition([0.01, 0.02], [False, False])
    assert above["censored"] == "above" and above["low"] == 0.02 and above["high"] == math.inf
    odd = bed_ignition([0.01, 0.02, 0.03], [False, True, False])
    assert not odd["monotone"] and odd["low"] == 0.01


def test_a_runs_cessation_is_between_the_first_still_step_and_the_step_before():
    levels = [0.05, 0.045, 0.04, 0.035, 0.03]
    r = run_cessation(levels, [0.02, 0.015, 0.01, 5e-5, 0.0])
    assert (r["low"], r["high"], r["censored"]) == (0.035, 0.04, None) and r["midpoint"] == pytest.approx(0.0375)
    assert not r["restarted"]
    assert run_cessation(levels[::-1], [0.0, 5e-5, 0.01, 0.015, 0.02])["midpoint"] == pytest.approx(0.0375)
    assert run_cessation(levels, [0.02] * 5)["censored"] == "below"
    assert run_cessation(levels, [0.0] * 5)["censored"] == "never moved"
    assert run_cessation(levels, [0.02, 0.0, 0.01, 0.0, 0.0])["restarted"]  # stopped at 0.045, moved again at 0.04


def _cessation_summary(stop_at):
    """sigma_phi (0, 0.5) x seed (1, 2, 3); each run carries Q* = 0.02 per step down to the step above
    ``stop_at[sigma][seed]`` and 0 from it on (None: never stops)."""
    levels = [0.05 - 0.005 * k for k in range(10)]
    names = []
    for t in levels:
        n = f"{round(t * 1000):03d}"
        names += [f"w{n}", f"e{n}"]
    names += ["transient", "steady"]
    q = np.zeros((2, 3, len(names)))
    for i, s in enumerate((0.0, 0.5)):
        for j in range(3):
            stop = stop_at[s][j]
            for k, t in enumerate(levels):
                moving = stop is None or t > stop + 1e-12
                q[i, j, 2 * k] = q[i, j, 2 * k + 1] = 0.02 if moving else 0.0
    return xr.Dataset({"scaled_flux": (("sigma_phi", "seed", "window"), q),
                       "total_flux": (("sigma_phi", "seed", "window"), q * 5.8e-4),
                       "mass_flux": (("sigma_phi", "seed", "window"), q * 5.8e-4 * 2700),
                       "d50_transport": (("sigma_phi", "seed", "window"), np.where(q > 0, 2e-4, np.nan)),
                       "run_complete": (("sigma_phi", "seed"), np.ones((2, 3)))},
                      coords={"sigma_phi": [0.0, 0.5], "seed": [1, 2, 3], "window": names})


def test_cessation_per_sample_is_the_mean_of_the_midpoints_over_the_runs_that_stopped():
    ds = _cessation_summary({0.0: [0.02, 0.03, 0.025], 0.5: [0.01, None, 0.015]})
    assert [t for t, _, _ in step_levels(ds)][:3] == pytest.approx([0.05, 0.045, 0.04])
    res = cessation(ds)
    mids = [0.0225, 0.0325, 0.0275]  # stopped at 0.02, 0.03, 0.025: midpoints with the step above
    assert res[0.0]["mean"] == pytest.approx(np.mean(mids)) and res[0.0]["n"] == 3
    # the SE: the midpoints' scatter and, per run, a uniform place inside its 0.005 interval (variance w^2 / 12)
    assert res[0.0]["se"] == pytest.approx(np.sqrt(np.var(mids, ddof=1) / 3 + 3 * 0.005**2 / 12 / 9))
    assert res[0.5]["n"] == 2 and res[0.5]["below"] == 1 and res[0.5]["mean"] == pytest.approx(0.015)
    se = np.sqrt(np.var([0.0125, 0.0175], ddof=1) / 2 + 2 * 0.005**2 / 12 / 4)
    table = threshold_table(cessation_source=ds)
    assert f"| 0.5 | — | — | 0.0150 ± {se:.4f} (2) | 1 / 0 |" in table


def _continuation_summary(stops):
    """The continuation of the protocol (campaigns/cessation-low.toml) on sigma_phi 0.5, seeds 1 and 2: Theta 0.01,
    then 0.005 down to 0.001; each run carries Q* = 0.02 down to the step above ``stops[seed]``."""
    levels = [0.01, 0.005, 0.004, 0.003, 0.002, 0.001]
    names = [f"{p}{round(t * 1000):03d}" for t in levels for p in "we"] + ["transient", "steady"]
    q = np.zeros((1, 2, len(names)))
    for j, seed in enumerate((1, 2)):
        for k, t in enumerate(levels):
            q[0, j, 2 * k] = q[0, j, 2 * k + 1] = 0.02 if t > stops[seed] + 1e-12 else 0.0
    return xr.Dataset({"scaled_flux": (("sigma_phi", "seed", "window"), q),
                       "total_flux": (("sigma_phi", "seed", "window"), q * 5.8e-4),
                       "mass_flux": (("sigma_phi", "seed", "window"), q * 5.8e-4 * 2700),
                       "d50_transport": (("sigma_phi", "seed", "window"), np.where(q > 0, 2e-4, np.nan)),
                       "run_complete": (("sigma_phi", "seed"), np.ones((1, 2)))},
                      coords={"sigma_phi": [0.5], "seed": [1, 2], "window": names})


def test_a_run_still_moving_at_the_lowest_step_is_followed_through_the_continuation():
    """sigma_phi 0.5, seed 2 never stops down to 0.005; its continuation stops it at 0.003 (interval 0.003-0.004).
    The continuation's steps at and above 0.005 are not used (the first protocol's own say there), and the runs
    that stopped in the first protocol (sigma_phi 0) keep their intervals."""
    ds = _cessation_summary({0.0: [0.02, 0.03, 0.025], 0.5: [0.01, None, 0.015]})
    ext = _continuation_summary({1: 0.01, 2: 0.003})  # seed 1 "stops" at 0.01 there: ignored, it stopped here
    res = cessation(ds, below=ext)
    runs = {r["seed"]: r for r in res[0.5]["runs"]}
    assert (runs[2]["low"], runs[2]["high"], runs[2]["censored"]) == (0.003, 0.004, None) and runs[2]["continued"]
    assert runs[1]["midpoint"] == pytest.approx(0.0125) and not runs[1].get("continued")
    assert res[0.5]["below"] == 0 and res[0.5]["continued"] == 1 and res[0.5]["n"] == 3
    assert res[0.5]["mean"] == pytest.approx(np.mean([0.0125, 0.0035, 0.0175]))
    assert res[0.0] == cessation(ds)[0.0] | {"continued": 0}
    table = threshold_table(cessation_source=ds, below=ext)
    assert "| 0 / 0 (1 followed below the lowest step) |" in table
    still = cessation(ds, below=_continuation_summary({1: 0.0, 2: 0.0}))  # moving at 0.001 too: still censored
    assert still[0.5]["below"] == 1 and still[0.5]["continued"] == 1


def test_a_continuation_is_used_only_where_it_still_moves_at_the_lowest_step_and_holds_the_run():
    """The continuation comes down from 0.1 in two steps, another history: where its run of the bed had stopped at
    0.005 already (seed 2 stops at 0.01 there), the run stays censored below 0.005 and is counted apart; where it
    does not hold the seed, the run stays censored too. A continuation with another dimension, or without steps
    below the first protocol's lowest, is refused naming --below."""
    ds = _cessation_summary({0.0: [0.02, 0.03, 0.025], 0.5: [0.01, None, 0.015]})
    res = cessation(ds, below=_continuation_summary({1: 0.01, 2: 0.01}))
    runs = {r["seed"]: r for r in res[0.5]["runs"]}
    assert runs[2]["censored"] == "below" and runs[2]["continuation_stopped"] and not runs[2].get("continued")
    assert res[0.5]["below"] == 1 and res[0.5]["continuation_stopped"] == 1 and res[0.5]["continued"] == 0
    assert "(1 stopped at the lowest step in the continuation)" in threshold_table(
        cessation_source=ds, below=_continuation_summary({1: 0.01, 2: 0.01}))
    lacks = cessation(ds, below=_continuation_summary({1: 0.0, 2: 0.003}).sel(seed=[1]))
    assert lacks[0.5]["below"] == 1 and lacks[0.5]["continued"] == 0
    from saltation.core.errors import SceneError

    ext = _continuation_summary({1: 0.0, 2: 0.003})
    with pytest.raises(SceneError, match="--below"):
        cessation(ds, below=ext.expand_dims(variant=["a", "b"]))
    with pytest.raises(SceneError, match="--below"):
        cessation(ds, below=ext.sel(window=["w010", "e010", "w005", "e005", "transient", "steady"]))


def test_the_two_paths_to_the_shared_step_are_compared_bed_by_bed():
    """sigma_phi 0.5, seeds 1-3 still move at 0.005 in the stepped-down protocol, carrying Q* 0.02, 0.01 and 0.004
    there; the continuation holds seeds 1 and 2 only, carrying 0.03 and 0.025 at that step: paired differences 0.01
    and 0.015, mean 0.0125, SE std([0.01, 0.015]) / sqrt(2) = 0.0025 (the seeds swapped would give 0.005 and 0.02,
    SE 0.0075), protocol mean 0.015, ratio 0.0275 / 0.015. Seed 3 is not in the continuation and the sigma_phi 0
    beds stopped above 0.005 (and are not in it either): none of them is paired. The page says it under the
    table."""
    ds = _cessation_summary({0.0: [0.02, 0.03, 0.025], 0.5: [None, None, None]})
    ds["scaled_flux"].loc[{"sigma_phi": 0.5, "seed": 2, "window": "e005"}] = 0.01
    ds["scaled_flux"].loc[{"sigma_phi": 0.5, "seed": 3, "window": "e005"}] = 0.004
    ext = _continuation_summary({1: 0.0, 2: 0.002})
    ext["scaled_flux"].loc[{"seed": 1, "window": "e005"}] = 0.03
    ext["scaled_flux"].loc[{"seed": 2, "window": "e005"}] = 0.025
    res = continuation_history(ds, ext)
    assert list(res) == [0.5]
    r = res[0.5]
    assert r["n"] == 2 and r["protocol"] == pytest.approx(0.015) and r["continuation"] == pytest.approx(0.0275)
    assert r["difference"] == pytest.approx(0.0125) and r["se"] == pytest.approx(0.0025)
    assert r["ratio"] == pytest.approx(0.0275 / 0.015)
    table = threshold_table(cessation_source=ds, below=ext)
    assert "sigma_phi 0.5: 0.0150 → 0.0275 (2 beds; +0.0125 ± 0.0025, x1.83)" in table
    assert "paths" not in threshold_table(cessation_source=ds)  # without a continuation, no comparison


def test_ignition_per_sample_from_an_ensemble_over_theta():
    th = [0.01, 0.02, 0.03, 0.04]
    first = {0.0: [3, 2, None], 0.5: [1, 0, 1]}  # index of the first Theta that moves; None: none
    q = np.zeros((2, 4, 3, 2))
    for i, s in enumerate((0.0, 0.5)):
        for j in range(3):
            f = first[s][j]
            for k in range(4):
                q[i, k, j, :] = 0.02 if f is not None and k >= f else 0.0
    ds = xr.Dataset({"scaled_flux": (("sigma_phi", "shields", "seed", "window"), q),
                     "total_flux": (("sigma_phi", "shields", "seed", "window"), q * 5.8e-4),
                     "mass_flux": (("sigma_phi", "shields", "seed", "window"), q * 5.8e-4 * 2700),
                     "d50_transport": (("sigma_phi", "shields", "seed", "window"), np.where(q > 0, 2e-4, np.nan)),
                     "run_complete": (("sigma_phi", "shields", "seed"), np.ones((2, 4, 3)))},
                    coords={"sigma_phi": [0.0, 0.5], "shields": th, "seed": [1, 2, 3],
                            "window": ["transient", "steady"]})
    res = ignition(ds)
    assert res[0.0]["mean"] == pytest.approx(np.mean([0.035, 0.025])) and res[0.0]["above"] == 1
    # the two bracketed sigma_phi = 0.5 beds agree (both between 0.01 and 0.02): the SE is that of the intervals
    assert res[0.5]["mean"] == pytest.approx(0.015) and res[0.5]["below"] == 1
    assert res[0.5]["se"] == pytest.approx(np.sqrt(2 * 0.01**2 / 12) / 2)
    se0 = np.sqrt(np.var([0.035, 0.025], ddof=1) / 2 + 2 * 0.01**2 / 12 / 4)
    assert f"| 0 | 0.0300 ± {se0:.4f} (2) | 0 / 1 |" in threshold_table(ignition_source=ds)
    # a campaign with variants: a row per (sigma_phi, variant), each from its own outcomes
    both = xr.concat([ds, ds.assign(scaled_flux=ds["scaled_flux"] * 0.0)], dim="variant")
    both = both.assign_coords(variant=["long", "still"])
    res2 = ignition(both)
    assert res2[(0.5, "variant long")]["mean"] == pytest.approx(0.015)
    assert res2[(0.5, "variant still")]["above"] == 3 and res2[(0.5, "variant still")]["n"] == 0
    assert "| 0.5, variant long |" in threshold_table(ignition_source=both)


def test_the_command_prints_the_table_and_refuses_no_folder(tmp_path, capsys):
    from saltation.cli import main

    ds = _cessation_summary({0.0: [0.02, 0.03, 0.025], 0.5: [0.01, None, 0.015]})
    (tmp_path / "ces").mkdir()
    ds.to_netcdf(tmp_path / "ces" / "summary.nc")
    assert main(["campaign", "thresholds", "--cessation", str(tmp_path / "ces")]) == 0
    se = np.sqrt(np.var([0.0225, 0.0325, 0.0275], ddof=1) / 3 + 3 * 0.005**2 / 12 / 9)
    assert f"| 0 | — | — | 0.0275 ± {se:.4f} (3) | 0 / 0 |" in capsys.readouterr().out
    assert main(["campaign", "thresholds"]) == 2
    assert "expected folders over Theta" in capsys.readouterr().err
    assert main(["campaign", "thresholds", "--below", str(tmp_path / "ces")]) == 2
    assert "--below" in capsys.readouterr().err


def test_each_size_class_stops_at_its_own_step():
    """Three classes (100, 250, 500 um; bed shares by V/d 0.2, 0.5, 0.3) under the stepped-down wind of the
    cessation protocol: the coarse class is still first (from the step 0.035 down), the middle one from 0.025, the
    fine one from 0.015, in every run of the sample; each class's threshold is the midpoint of its first still step
    and the step above (0.0375, 0.0275, 0.0175).
    A class with too few grains in a bed is left out."""
    from saltation.studies.paper.thresholds import class_cessation, class_cessation_table

    ds = _cessation_summary({0.0: [None, None, None], 0.5: [None, None, None]}).isel(sigma_phi=[1])
    levels = [0.05 - 0.005 * k for k in range(10)]
    stops = {0: 0.015, 1: 0.025, 2: 0.035}
    names = [str(w) for w in ds["window"].values]
    share = np.array([0.2, 0.5, 0.3])
    tf = np.zeros((1, 3, len(names), 3))
    qs = np.zeros((1, 3, len(names)))
    for k, t in enumerate(levels):
        moving = np.array([t > stops[c] + 1e-12 for c in range(3)], float)
        for col in (2 * k, 2 * k + 1):
            q = share * moving * 0.02
            qs[..., col] = q.sum()
            tf[:, :, col] = q / q.sum() if q.sum() > 0 else np.nan
    ds = ds.assign(scaled_flux=(("sigma_phi", "seed", "window"), qs),
                   transport_fraction=(("sigma_phi", "seed", "window", "diameter"), tf),
                   bed_area_fraction=(("sigma_phi", "seed", "diameter"), np.broadcast_to(share, (1, 3, 3)).copy()),
                   bed_grain_count=(("sigma_phi", "seed", "diameter"),
                                    np.broadcast_to([50.0, 200.0, 40.0], (1, 3, 3)).copy()),
                   d50_bed=(("sigma_phi", "seed"), np.full((1, 3), 250e-6)))
    ds = ds.assign_coords(diameter=[100e-6, 250e-6, 500e-6])
    rows = class_cessation(ds)[0.5]
    assert [r["x"] for r in rows] == pytest.approx([0.4, 1.0, 2.0])
    assert [r["mean"] for r in rows] == pytest.approx([0.0175, 0.0275, 0.0375])  # first still step + 0.0025
    assert all(r["n"] == 3 for r in rows)
    few = ds.assign(bed_grain_count=ds["bed_grain_count"].where(ds["diameter"] < 400e-6, 5.0))
    assert len(class_cessation(few)[0.5]) == 2
    assert "| 0.5 | 2.00 | 0.0375" in class_cessation_table(ds)


def _class_summary(levels, stops, share=(0.2, 0.5, 0.3)):
    """sigma_phi 0.5 x seeds 1-3, three classes (100, 250, 500 um; bed shares by V/d ``share``), each carrying its
    share of Q* = 0.02 at every step above ``stops[class]``; windows wNNN / eNNN of ``levels``."""
    names = [f"{p}{round(t * 1000):03d}" for t in levels for p in "we"] + ["transient", "steady"]
    share = np.asarray(share)
    tf = np.full((1, 3, len(names), 3), np.nan)
    qs = np.zeros((1, 3, len(names)))
    for k, t in enumerate(levels):
        q = share * np.array([t > stops[c] + 1e-12 for c in range(3)], float) * 0.02
        for col in (2 * k, 2 * k + 1):
            qs[..., col] = q.sum()
            if q.sum() > 0:
                tf[:, :, col] = q / q.sum()
    dims = ("sigma_phi", "seed")
    return xr.Dataset({"scaled_flux": ((*dims, "window"), qs), "total_flux": ((*dims, "window"), qs * 5.8e-4),
                       "mass_flux": ((*dims, "window"), qs * 1.6),
                       "d50_transport": ((*dims, "window"), np.where(qs > 0, 2e-4, np.nan)),
                       "run_complete": (dims, np.ones((1, 3))),
                       "transport_fraction": ((*dims, "window", "diameter"), tf),
                       "bed_area_fraction": ((*dims, "diameter"), np.broadcast_to(share, (1, 3, 3)).copy()),
                       "bed_grain_count": ((*dims, "diameter"), np.full((1, 3, 3), 50.0)),
                       "d50_bed": (dims, np.full((1, 3), 250e-6))},
                      coords={"sigma_phi": [0.5], "seed": [1, 2, 3], "window": names,
                              "diameter": [100e-6, 250e-6, 500e-6]})


def test_a_size_class_still_moving_at_the_lowest_step_is_followed_through_the_continuation():
    """The fine class (100 um) still moves at the protocol's lowest step, 0.005; the continuation (0.01, then 0.005
    down to 0.001) stops it from 0.002 on: its threshold is 0.0025, while the two coarser classes keep theirs."""
    from saltation.studies.paper.thresholds import class_cessation

    first = _class_summary([0.05 - 0.005 * k for k in range(10)], {0: 0.002, 1: 0.025, 2: 0.035})
    ext = _class_summary([0.01, 0.005, 0.004, 0.003, 0.002, 0.001], {0: 0.002, 1: 0.025, 2: 0.035})
    alone = class_cessation(first)[0.5]
    assert alone[0]["below"] == 3 and alone[0]["n"] == 0
    rows = class_cessation(first, below=ext)[0.5]
    assert [r["mean"] for r in rows] == pytest.approx([0.0025, 0.0275, 0.0375])
    assert rows[0]["below"] == 0 and rows[0]["n"] == 3


def test_a_size_class_still_over_one_step_and_moving_again_stops_where_it_stays_still():
    """A class of a few grains is intermittent: in seed 1 the fine class (100 um) carries nothing over the last
    second of Theta 0.03 and moves again at 0.025 and 0.02 before it stops from 0.015 down. Its stop is where it stays
    still (0.0175 in every run, not 0.0325 for that one), and the run is counted as intermittent; the whole bed's
    cessation keeps its first-still rule (it is not intermittent here)."""
    from saltation.studies.paper.thresholds import class_cessation, class_cessation_table, run_cessation

    ds = _class_summary([0.05 - 0.005 * k for k in range(10)], {0: 0.015, 1: 0.025, 2: 0.035})
    tf = ds["transport_fraction"].values.copy()
    names = [str(w) for w in ds["window"].values]
    for w in ("w030", "e030"):
        col = names.index(w)
        tf[0, 0, col, 0] = 0.0  # seed 1's fine class still over that step
    ds = ds.assign(transport_fraction=(ds["transport_fraction"].dims, tf))
    rows = class_cessation(ds)[0.5]
    assert rows[0]["mean"] == pytest.approx(0.0175) and rows[0]["n"] == 3
    assert rows[0]["intermittent"] == 1 and rows[1]["intermittent"] == 0
    # the first-still rule alone would have put that run's stop at 0.0325
    levels = [0.05 - 0.005 * k for k in range(10)]
    rate = [0.0 if t == pytest.approx(0.03) else (0.02 if t > 0.015 + 1e-12 else 0.0) for t in levels]
    assert run_cessation(levels, rate)["midpoint"] == pytest.approx(0.0325)
    assert run_cessation(levels, rate, sustained=True)["midpoint"] == pytest.approx(0.0175)
    assert "| 0.5 | 0.40 | 0.0175 ± 0.0008 (3) | 0 / 0 | 1 |" in class_cessation_table(ds)  # the SE holds the step


def _over_theta(first, thetas, seeds, variants=None):
    """A summary over (shields, seed[, variant]) of sigma_phi 0.5: the run moves (Q* 0.02) from the index
    ``first[variant][seed]`` of ``thetas`` on (None: never)."""
    vs = variants or [None]
    q = np.zeros((len(vs), len(thetas), len(seeds), 2))
    for v, name in enumerate(vs):
        for j, seed in enumerate(seeds):
            f = first[name][seed]
            for k in range(len(thetas)):
                q[v, k, j, :] = 0.02 if f is not None and k >= f else 0.0
    dims = ("variant", "shields", "seed", "window")
    coords = {"variant": vs, "shields": thetas, "seed": seeds, "window": ["transient", "steady"]}
    ds = xr.Dataset({"scaled_flux": (dims, q), "total_flux": (dims, q * 5.8e-4), "mass_flux": (dims, q * 1.6),
                     "d50_transport": (dims, np.where(q > 0, 2e-4, np.nan)),
                     "run_complete": (dims[:3], np.ones(q.shape[:3]))}, coords=coords)
    ds = ds.assign_coords(sigma_phi=0.5)
    return ds.isel(variant=0, drop=True) if variants is None else ds


def test_the_same_beds_run_again_are_compared_pair_by_pair():
    """Reference over Theta 0.01-0.04, seeds 1-3; the runs again over 0.02-0.04, seeds 1-4 (seed 4 is not in the
    reference: left out), two variants. "long": seed 1 moves from 0.02 where the reference moved from 0.03
    (one pair gained), seeds 2 and 3 as the reference: 9 pairs, 8 the same, McNemar p = 1 (1 of 1 discordant,
    two-sided: 2 x 0.5 = 1). Its bracketed beds on 0.02-0.04: seed 2 both 0.025 (moves from 0.03), seed 3 both
    0.035; seed 1 moves from the lowest there (censored): shift 0 ± 0 over 2 beds. "still": nothing moves, so the
    pairs where the reference moves are lost: 0.03 and 0.04 of seeds 1 and 2, 0.04 of seed 3, 5 of 9, the other 4
    still in both; McNemar's p = 2 x 0.5^5 = 0.0625."""
    ref = _over_theta({None: {1: 2, 2: 2, 3: 3}}, [0.01, 0.02, 0.03, 0.04], [1, 2, 3])
    again = _over_theta({"long": {1: 0, 2: 1, 3: 2, 4: 0}, "still": {1: None, 2: None, 3: None, 4: None}},
                        [0.02, 0.03, 0.04], [1, 2, 3, 4], variants=["long", "still"])
    res = ignition_against(again, ref)
    long, still = res[(0.5, "variant long")], res[(0.5, "variant still")]
    assert (long["pairs"], long["same"], long["gained"], long["lost"]) == (9, 8, 1, 0)
    assert long["p"] == pytest.approx(1.0)
    assert long["shift_n"] == 2 and long["shift"] == pytest.approx(0.0) and long["shift_se"] == pytest.approx(0.0)
    assert (still["pairs"], still["same"], still["gained"], still["lost"]) == (9, 4, 0, 5)
    assert still["p"] == pytest.approx(2 * 0.5 ** 5)
    assert still["shift_n"] == 0
    table = ignition_against_table(again, ref)
    assert "| 0.5, variant long | 9 | 8 | 1 / 0 | 1 | +0.0000 ± 0.0000 (2) |" in table
    assert "| 0.5, variant still | 9 | 4 | 0 / 5 | 0.062 | — |" in table
    # a bed that ignites later than in the reference: seed 2 from 0.04 instead of 0.03 (one pair lost), so its
    # midpoint on 0.02-0.04 moves from 0.025 to 0.035; with seed 3 unchanged the shift is +0.005 ± 0.005 (2 beds)
    later = _over_theta({"long": {1: 0, 2: 2, 3: 2, 4: 0}}, [0.02, 0.03, 0.04], [1, 2, 3, 4], variants=["long"])
    r = ignition_against(later, ref)[(0.5, "variant long")]
    assert (r["gained"], r["lost"]) == (1, 1) and r["p"] == pytest.approx(1.0)
    assert r["shift_n"] == 2 and r["shift"] == pytest.approx(0.005) and r["shift_se"] == pytest.approx(0.005)
    # an incomplete run is no pair: seed 1 at 0.02 (the gained pair) not complete
    cut = later.copy(deep=True)
    cut["run_complete"].loc[{"variant": "long", "shields": 0.02, "seed": 1}] = 0.0
    r = ignition_against(cut, ref)[(0.5, "variant long")]
    assert (r["pairs"], r["gained"], r["lost"]) == (8, 0, 1)
    # a reference of another sample (a one-sample folder: a scalar sigma_phi) holds none of these beds
    other = ignition_against(again, ref.assign_coords(sigma_phi=0.3))[(0.5, "variant long")]
    assert other["pairs"] == 0
    assert "| 0.5, variant still | 0 | 0 | 0 / 0 | — | — |" in ignition_against_table(
        again, ref.assign_coords(sigma_phi=0.3))
    # a reference along sigma_phi finds the sample's beds by its value; one with another dimension is refused
    still_ref = ref.assign(scaled_flux=ref["scaled_flux"] * 0.0).assign_coords(sigma_phi=0.0)  # the other sample
    wide = xr.concat([still_ref, ref], dim="sigma_phi")
    assert ignition_against(again, wide)[(0.5, "variant long")] == long
    from saltation.core.errors import SceneError

    with pytest.raises(SceneError, match="^--against = .*it has variant"):
        ignition_against(again, again)


def test_the_threshold_figure_draws_both_panels_from_the_protocol_and_its_continuation(tmp_path, capsys):
    """The figure of the table (docs/reproduction.md): panel (a) the sample's cessation threshold (mean ± SE of its
    three runs) and Bagnold's two lines; panel (b) each class's cessation threshold at d_i / d50,b, and the slope
    of a threshold proportional to d_i through the class nearest d50,b. Saved as a PNG of 10 x 4 inches at the
    style's 150 dpi; the command refuses --figure without --cessation, naming it."""
    import matplotlib.image as mpimg

    from saltation.cli import main
    from saltation.studies.paper.thresholds import (BAGNOLD_FLUID, BAGNOLD_IMPACT, class_cessation,
                                                    threshold_axes, threshold_figure)

    first = _class_summary([0.05 - 0.005 * k for k in range(10)], {0: 0.002, 1: 0.025, 2: 0.035})
    ext = _class_summary([0.01, 0.005, 0.004, 0.003, 0.002, 0.001], {0: 0.002, 1: 0.025, 2: 0.035})
    fig = threshold_axes(None, first, below=ext)
    ax, bx = fig.axes
    ces = cessation(first, below=ext)
    drawn = [line for line in ax.lines if line.get_marker() == "s"]
    assert len(drawn) == 1 and drawn[0].get_ydata()[0] == pytest.approx(ces[0.5]["mean"])
    flat = sorted(float(line.get_ydata()[0]) for line in ax.lines if line.get_linestyle() in ("--", ":"))
    assert flat == pytest.approx([BAGNOLD_IMPACT, BAGNOLD_FLUID])
    rows = class_cessation(first, below=ext)[0.5]
    points = [line for line in bx.lines if line.get_marker() == "o"]
    assert len(points) == 1
    assert list(points[0].get_xdata()) == pytest.approx([r["x"] for r in rows])  # 0.4, 1.0, 2.0
    assert list(points[0].get_ydata()) == pytest.approx([0.0025, 0.0275, 0.0375])
    slope = [line for line in bx.lines if line.get_linestyle() == "--"][0]
    x, y = slope.get_xdata(), slope.get_ydata()
    assert y[1] / y[0] == pytest.approx(x[1] / x[0]) and y[0] == pytest.approx(0.0275 * x[0] / 1.0)
    path = threshold_figure(None, first, tmp_path / "t.png", below=ext)
    image = mpimg.imread(path)
    assert image.shape[:2] == (600, 1500)
    assert main(["campaign", "thresholds", "--figure", str(tmp_path / "u.png"), str(tmp_path)]) == 2
    assert capsys.readouterr().err.strip().endswith("expected --cessation DIR: the figure draws both thresholds")
    assert not (tmp_path / "u.png").exists()
