"""The tables of the ensemble: per (sigma_phi, Theta), the onset fraction and the steady flux and d50,t over the seeds.

``saltation campaign tables DIR [DIR ...]`` prints them (docs/campaigns.md, Tables).
"""

from __future__ import annotations

import numpy as np

from ...campaign.records import is_light
from ...core.errors import SceneError
from ...observe.fluxes import uniform_speed_d50
from .statistics import TRANSPORT_THRESHOLD, mean_all, mean_moving, number, onset, steady_window
from .verdicts import binomial_interval


def _cell(mean, se, scale, digits):
    if not np.isfinite(mean):
        return "—"
    text = f"{mean * scale:.{digits}f}"
    return text + (f" ± {se * scale:.{digits}f}" if np.isfinite(se) else "")


def ensemble_tables(ds, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """Markdown tables of the steady results per (sigma_phi, Theta): the onset fraction, the same with its exact
    (Clopper-Pearson) 95 % interval, rho_p Q over all seeds and over the moving seeds, and d50,t over the moving
    seeds, each mean ± 1 SE (no ± for a single value)."""
    for name in ("sigma_phi", "shields"):
        if name not in ds.dims:
            raise SceneError("summary", str(ds.attrs.get("campaign", "?")), f"expected a campaign over {name} for "
                                                                            "the tables")
    w = steady_window(ds)
    on = onset(ds, threshold)
    sig = [float(s) for s in ds["sigma_phi"].values]
    th = [float(t) for t in ds["shields"].values]
    head = "| sigma_phi \\ Theta | " + " | ".join(f"{t:g}" for t in th) + " |"
    rule = "|---|" + "---|" * len(th)

    def table(cell):
        return [head, rule] + ["| " + f"{s:g} | " + " | ".join(cell(s, t) for t in th) + " |" for s in sig]

    def frac(s, t):
        n = int(on["seeds_complete"].sel(sigma_phi=s, shields=t))
        return f"{int(on['seeds_transporting'].sel(sigma_phi=s, shields=t))}/{n}" if n else "—"

    def interval(s, t):
        n = int(on["seeds_complete"].sel(sigma_phi=s, shields=t))
        k = int(on["seeds_transporting"].sel(sigma_phi=s, shields=t))
        if not n:
            return "—"
        lo, hi = binomial_interval(k, n)
        return f"{k}/{n} [{lo:.2f}, {hi:.2f}]"

    mass_all = mean_all(ds, "mass_flux", threshold).sel(window=w)
    mass_mov = mean_moving(ds, "mass_flux", threshold).sel(window=w)
    d50 = mean_moving(ds, "d50_transport", threshold).sel(window=w)

    def est(e, scale, digits):
        return lambda s, t: _cell(float(e.mean.sel(sigma_phi=s, shields=t)), float(e.se.sel(sigma_phi=s, shields=t)),
                                  scale, digits)

    n_max = int(on["seeds_complete"].max())
    lines = [f"Onset fraction: seeds that transport (steady Q* > {number(threshold)}) of the complete seeds "
             f"({n_max} at most per cell):", ""] + table(frac)
    lines += ["", "The same with the exact (Clopper-Pearson) 95 % interval of each fraction "
                  "(studies/paper/verdicts.py: binomial_interval):", ""] + table(interval)
    lines += ["", f"Steady flux rho_p Q [g/m/s], mean over all seeds (a seed without transport counts as 0) ± 1 SE "
                  f"({w} window):", ""] + table(est(mass_all, 1e3, 1))
    lines += ["", "Steady flux rho_p Q [g/m/s], mean over the seeds that transport ± 1 SE (—: no seed transports):",
              ""] + table(est(mass_mov, 1e3, 1))
    lines += ["", "Steady d50,t [um], mean over the seeds that transport ± 1 SE (—: no seed transports):", ""] \
        + table(est(d50, 1e6, 1))
    ratio = mean_moving(ds, ds["d50_transport"] / ds["d50_bed"], threshold).sel(window=w)
    one = uniform_speed_ratio(ds)
    lines += ["", "Steady d50,t / d50,b, mean over the seeds that transport ± 1 SE, and (last column) what it would be "
                  "if every grain moved at one speed (Q_i ∝ V_i / d_i, observe/fluxes.py: uniform_speed_d50; mean over "
                  "the beds whose grains the summary holds): the sorting is the difference.", "",
              head[:-1] + "| one speed |", rule + "---|"]
    for s in sig:
        lines.append("| " + f"{s:g} | " + " | ".join(est(ratio, 1.0, 3)(s, t) for t in th) + f" | {one[s]} |")
    return "\n".join(lines)


def uniform_speed_ratio(ds) -> dict:
    """Per sample sigma_phi: uniform_speed_d50 / d50,b of its beds whose records keep their grains (seed 1, or a
    member without seeds: campaign/records.py, ``is_light``), as text ``mean ± SE (beds)``. Only those: a summary
    built beside a folder's local outputs (``runs/``) holds the other seeds' grains too, and the column would then
    differ from a clone's, which has the records alone."""
    out = {}
    if "grain_diameter" not in ds or "grain_fixed" not in ds:
        return {float(s): "—" for s in ds["sigma_phi"].values}
    d = ds["grain_diameter"]
    fixed = ds["grain_fixed"]
    for s in (float(v) for v in ds["sigma_phi"].values):
        vals = []
        for seed in ds["seed"].values if "seed" in d.dims else [None]:
            if seed is not None and is_light({"seed": seed}):
                continue
            sel = {"sigma_phi": s} | ({"seed": seed} if seed is not None else {})
            dd = d.sel(**sel).isel(shields=0).values
            ff = fixed.sel(**sel).isel(shields=0).values
            db = float(ds["d50_bed"].sel(**sel).isel(shields=0))
            ok = np.isfinite(dd) & (np.nan_to_num(ff) == 0)
            if ok.sum() and np.isfinite(db):
                vals.append(uniform_speed_d50(dd[ok]) / db)
        if not vals:
            out[s] = "—"
        else:
            m = float(np.mean(vals))
            out[s] = f"{m:.3f}" + (f" ± {np.std(vals, ddof=1) / np.sqrt(len(vals)):.3f}" if len(vals) > 1 else "") \
                + f" ({len(vals)})"
    return out
