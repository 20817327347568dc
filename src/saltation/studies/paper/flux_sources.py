"""The flux level per data source: the model's steady Q* against each public rendering of the wind-tunnel data,
pooled and for the widest sample alone, and against the paper's own model points of Fig. 4.

The flux level of :mod:`.flux_level` compares with one digitisation of Creyssels et al. (2009). The same experiment
is found in other forms (:data:`.reference.FLUX_SOURCES`): its table as quoted with the grain density 2500 kg/m^3, the
table's own scaled columns, a (Theta, Q*) reading of a figure. They differ by several per cent in Theta and in Q*,
and the grain density that scales a dimensional source moves Q* as rho_p^(-3/2) roughly, so the model/data ratio
depends on the source. This module gives it per source.

Level of a comparison
    the geometric mean over Theta of the ratio model / reference, over the Shields numbers where both have a value
    (the reference interpolated linearly in Theta inside its own range, never extrapolated) and the model has at
    least :data:`.flux_level.MIN_FIT_RUNS` runs that transport. Its SE is the model's alone, by the delta method:
    SE(log level) = sqrt(sum_i (SE_i / Q*_i)^2) / k over the k Shields numbers. The data's stated 5 % on Q and
    10 % on Theta are systematic for a source (one tunnel, one calibration), so they are not averaged down: they
    are said beside the table.
Pooled / sigma_phi = 0.5
    the model's Q* at a Shields number is the mean over the runs that transport, pooled over the samples and seeds
    (as :mod:`.flux_level`), or over the seeds of sigma_phi = 0.5 alone: pooling weights the narrow samples, whose
    moving seeds near the onset are few.
The paper's own points
    per sample sigma_phi, the ratio of the model's mean over its moving seeds to the paper's single run, as
    digitised (:func:`.reference.paper_fig4_points`), at each Theta both have; the level per sample and over all
    points. The paper's points carry no error bar (one run each): a ratio within about 2 SE of the model's scatter
    of one run (the seed SD, not the SE) is as close as one run can be.

    >>> from saltation.studies.paper.flux_sources import flux_sources_table  # doctest: +SKIP
    >>> print(flux_sources_table(["results/paper", "results/paper-onset"]))  # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np

from .flux_level import MIN_FIT_RUNS
from .reference import FLUX_SOURCES, paper_fig4_points, scaled_source, source_density
from .statistics import SEED, TRANSPORT_THRESHOLD, steady_window, transports, with_seed
from .summaries import open_summaries

#: The widest sample, reported alone beside the pooled level.
WIDE_SAMPLE = 0.5


def moving_scaled_flux(source, threshold: float = TRANSPORT_THRESHOLD) -> dict:
    """The steady Q* of every run that transports: ``{(sigma_phi, Theta): array over seeds}``."""
    ds = with_seed(open_summaries(source))
    w = steady_window(ds)
    moving = transports(ds, threshold)
    q = ds["scaled_flux"].sel(window=w)
    out = {}
    for s in (float(v) for v in ds["sigma_phi"].values):
        for t in (float(v) for v in ds["shields"].values):
            mov = moving.sel(sigma_phi=s, shields=t).transpose(SEED).values
            vals = q.sel(sigma_phi=s, shields=t).transpose(SEED).values
            out[(s, t)] = vals[(mov > 0.5) & np.isfinite(vals)]
    return out


def _pool(runs: dict, sigma_phi: float | None) -> dict:
    """Theta -> the moving Q* values, pooled over the samples (``sigma_phi`` None) or of one sample."""
    pooled: dict[float, list] = {}
    for (s, t), v in runs.items():
        if sigma_phi is None or math.isclose(s, sigma_phi):
            pooled.setdefault(t, []).extend(v.tolist())
    return {t: np.asarray(v, float) for t, v in sorted(pooled.items())}


def geometric_level(ratios, rel_se) -> tuple[float, float]:
    """The geometric mean of ``ratios`` and its SE by the delta method from the ratios' relative SEs ``rel_se``:
    SE(log level) = sqrt(sum rel_se^2) / k over the k ratios (the module docstring)."""
    r, e = np.asarray(ratios, float), np.asarray(rel_se, float)
    lv = float(math.exp(np.mean(np.log(r))))
    return lv, lv * float(math.sqrt(np.sum(e * e))) / r.size


def level(model: dict, theta_ref, q_ref, min_runs: int = MIN_FIT_RUNS) -> dict:
    """The level of the model ``{Theta: Q* values}`` against a reference (Theta, Q*) (see the module docstring).

    Returns ``{"level", "level_se", "points": [(Theta, model mean, model SE, reference, ratio), ...]}``.
    """
    theta_ref, q_ref = np.asarray(theta_ref, float), np.asarray(q_ref, float)
    points = []
    for t, vals in model.items():
        if vals.size < max(min_runs, 2) or not (theta_ref.min() <= t <= theta_ref.max()):
            continue
        m = float(vals.mean())
        se = float(vals.std(ddof=1) / math.sqrt(vals.size))
        ref = float(np.interp(t, theta_ref, q_ref))
        points.append((t, m, se, ref, m / ref))
    if not points:
        return {"level": math.nan, "level_se": math.nan, "points": []}
    lv, se = geometric_level([p[4] for p in points], [p[2] / p[1] for p in points])
    return {"level": lv, "level_se": se, "points": points}


def levels_by_source(source, threshold: float = TRANSPORT_THRESHOLD, rho_p: float | None = None,
                     runs: dict | None = None) -> list[dict]:
    """One row per data source: its level pooled over the samples and for sigma_phi = 0.5 alone (``runs``: the
    result of :func:`moving_scaled_flux`, if already read)."""
    runs = moving_scaled_flux(source, threshold) if runs is None else runs
    pooled, wide = _pool(runs, None), _pool(runs, WIDE_SAMPLE)
    rows = []
    for name, (_, kind, _, _, what) in FLUX_SOURCES.items():
        th, q = scaled_source(name, rho_p=rho_p)
        rows.append({"source": name, "what": what, "rho_p": source_density(name, rho_p),
                     "pooled": level(pooled, th, q), "wide": level(wide, th, q)})
    return rows


def paper_points_comparison(source, threshold: float = TRANSPORT_THRESHOLD, runs: dict | None = None) -> dict:
    """The model against the paper's own Fig. 4 points, per sample and over all: ``{"samples": {sigma_phi:
    {"points": [(Theta, mean, SE, SD, n, paper, ratio)], "level", "level_se"}}, "level", "level_se"}``; a point
    needs at least 2 moving seeds."""
    runs = moving_scaled_flux(source, threshold) if runs is None else runs
    paper = paper_fig4_points()
    samples, all_pts = {}, []
    for s, (th, q) in paper.items():
        pts = []
        for t, qp in zip(th, q):
            key = next((k for k in runs if math.isclose(k[0], s) and math.isclose(k[1], t)), None)
            if key is None or runs[key].size < 2:
                continue
            v = runs[key]
            m, sd = float(v.mean()), float(v.std(ddof=1))
            pts.append((float(t), m, sd / math.sqrt(v.size), sd, int(v.size), float(qp), m / float(qp)))
        if not pts:
            continue
        lv, se = geometric_level([p[6] for p in pts], [p[2] / p[1] for p in pts])
        samples[s] = {"points": pts, "level": lv, "level_se": se}
        all_pts.extend(pts)
    if not all_pts:
        return {"samples": samples, "level": math.nan, "level_se": math.nan, "n": 0}
    lv, se = geometric_level([p[6] for p in all_pts], [p[2] / p[1] for p in all_pts])
    return {"samples": samples, "level": lv, "level_se": se, "n": len(all_pts)}


def _lv(r: dict) -> str:
    if not math.isfinite(r["level"]):
        return "—"
    return f"{r['level']:.2f} ± {r['level_se']:.2f} ({len(r['points'])})"


def flux_sources_table(source, threshold: float = TRANSPORT_THRESHOLD, rho_p: float | None = None) -> str:
    """:func:`levels_by_source` and :func:`paper_points_comparison` as Markdown."""
    runs = moving_scaled_flux(source, threshold)
    rows = levels_by_source(source, threshold, rho_p, runs=runs)
    lines = ["The level of the model's steady Q* against each rendering of Creyssels et al. (2009): the geometric "
             "mean over Theta of model / data, ± the model's SE (Shields numbers in brackets; the data's 5 % on Q "
             "and 10 % on Theta are systematic and not included):", "",
             "| source | what it is | rho_p scaling it [kg/m^3] | level, pooled over sigma_phi | "
             f"level, sigma_phi = {WIDE_SAMPLE:g} alone |", "|---|---|---|---|---|"]
    for r in rows:
        rp = "—" if r["rho_p"] is None else f"{r['rho_p']:g}"
        lines.append(f"| {r['source']} | {r['what']} | {rp} | {_lv(r['pooled'])} | {_lv(r['wide'])} |")
    if rho_p is None:
        # the digitised source gives no density: the table's 2500 kg/m^3 beside the default assumption
        rp = FLUX_SOURCES["creyssels2009-table"][2]
        th, q = scaled_source("creyssels2009-digitised", rho_p=rp)
        lines.append(f"| creyssels2009-digitised | the same, scaled with the table's density | {rp:g} | "
                     f"{_lv(level(_pool(runs, None), th, q))} | {_lv(level(_pool(runs, WIDE_SAMPLE), th, q))} |")
    cmp = paper_points_comparison(source, threshold, runs=runs)
    lines += ["", "The model against the paper's own points of Fig. 4 (digitised; one run each in the paper), "
                  "mean over the moving seeds ± SE, and the seeds' SD (the scatter of one run):", "",
              "| sigma_phi | level, model / paper | Theta: model (SD, moving seeds) / paper |", "|---|---|---|"]
    for s, r in cmp["samples"].items():
        pts = "; ".join(f"{p[0]:g}: {p[1]:.4f} ({p[3]:.4f}, {p[4]}) / {p[5]:.4f}" for p in r["points"])
        lines.append(f"| {s:g} | {r['level']:.2f} ± {r['level_se']:.2f} | {pts} |")
    if math.isfinite(cmp["level"]):
        lines.append(f"| all | {cmp['level']:.2f} ± {cmp['level_se']:.2f} ({cmp['n']} points) | |")
    return "\n".join(lines)
