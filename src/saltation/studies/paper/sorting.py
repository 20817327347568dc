"""Does the sorting survive a change of law? d50,t / d50,b per sample under each variant against the reference.

The paper's finding 2 (Fig. 6) is that d50,t / d50,b of the steady transport falls as the bed's size
distribution widens. A campaign with ``[variants]`` (``restitution.toml``: Table 1's contact law against
one restitution for every pair) asks whether that survives the change. For each sample sigma_phi and each
variant:

- per seed, the seed's d50,t / d50,b (steady window, Eq. 15 over Eq. 15 of the bed) averaged over the
  Shields numbers at which that seed transports; the seed is the unit, since one bed serves every Theta;
- over the seeds, the mean and its standard error;
- the difference variant - reference, with the two-sample standard error (each law settles its own bed, so
  the two sides share no bed: unpaired) and Welch-Satterthwaite's degrees of freedom;
- two one-sided tests at ``alpha`` = 5 % each (:func:`..verdicts.equivalence`): the sorting **holds** under
  the variant where the 90 % interval of the difference lies inside +-``margin`` (stated before the runs:
  docs/reproduction.md, 0.05), **fails** where it lies wholly outside, is **undecided** otherwise. A sample
  of one diameter (sigma_phi = 0) gives 1 on both sides and no spread: it holds trivially, and says so.

Beside each side, what d50,t / d50,b would be if every grain moved at one speed (Q_i proportional to V_i /
d_i: :func:`saltation.observe.fluxes.uniform_speed_d50`, over the beds whose grains the summary holds): the
sorting proper is the distance from it.

>>> import numpy as np, xarray as xr
>>> r = np.array([[[0.53, 0.54, 0.52], [0.55, 0.56, 0.54]]])             # (sigma_phi, variant, seed)
>>> ds = xr.Dataset({"d50_transport": (("sigma_phi", "shields", "variant", "seed", "window"),
...                                    (r * 250e-6)[:, None, :, :, None]),
...                  "d50_bed": (("sigma_phi", "shields", "variant", "seed"), np.full((1, 1, 2, 3), 250e-6)),
...                  "scaled_flux": (("sigma_phi", "shields", "variant", "seed", "window"), np.full((1, 1, 2, 3, 1), 0.02)),
...                  "run_complete": (("sigma_phi", "shields", "variant", "seed"), np.ones((1, 1, 2, 3)))},
...                 coords={"sigma_phi": [0.5], "shields": [0.04], "variant": ["table1", "constant"],
...                         "seed": [1, 2, 3], "window": ["steady"]})
>>> row = compare_sorting(ds)[0]
>>> round(row["diff"], 3), round(row["se"], 4), row["verdict"]
(0.02, 0.0082, 'holds')
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from .sensitivity import VARIANT, variants
from .statistics import SEED, mean_se, steady_window, transports, with_seed
from .tables import uniform_speed_ratio
from .verdicts import equivalence

#: The margin of the difference of d50,t / d50,b, stated before the restitution runs (docs/reproduction.md).
MARGIN = 0.05
#: Each one-sided test's level: the 90 % interval.
ALPHA = 0.05


def seed_ratios(ds, variant: str, sigma_phi: float) -> np.ndarray:
    """Per seed of ``variant`` and ``sigma_phi``: d50,t / d50,b of the steady window averaged over the Shields
    numbers at which the seed transports (NaN for a seed that never does)."""
    ds = with_seed(ds)
    sel = {VARIANT: variant, "sigma_phi": sigma_phi}
    w = steady_window(ds)
    ratio = (ds["d50_transport"].sel(window=w, drop=True) / ds["d50_bed"]).where(transports(ds)).sel(sel)
    other = [d for d in ratio.dims if d != SEED]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a seed that never moves: NaN, as intended
        return ratio.mean(other, skipna=True).values if other else ratio.values


def _welch_dof(se1: float, n1: int, se2: float, n2: int) -> float:
    num = (se1 ** 2 + se2 ** 2) ** 2
    den = (se1 ** 4 / (n1 - 1) if n1 > 1 else 0.0) + (se2 ** 4 / (n2 - 1) if n2 > 1 else 0.0)
    return num / den if den > 0 else math.nan


def compare_sorting(ds, reference: str | None = None, margin: float = MARGIN, alpha: float = ALPHA) -> list[dict]:
    """One row per (variant other than ``reference``, sigma_phi): each side's mean d50,t / d50,b over its seeds
    with SE and count, the one-speed value of each side, the difference, its SE and Welch degrees of freedom, the
    ``1 - 2 alpha`` interval and the verdict against ``+-margin`` (see the module docstring)."""
    names, ref = variants(ds, reference)
    speed = {v: uniform_speed_ratio(ds.sel({VARIANT: v})) for v in names}
    rows = []
    for var in names:
        if var == ref:
            continue
        for s in (float(x) for x in ds["sigma_phi"].values):
            (m1, se1, n1), (m2, se2, n2) = mean_se(seed_ratios(ds, ref, s)), mean_se(seed_ratios(ds, var, s))
            row = {"variant": var, "sigma_phi": s, "ref": (m1, se1, n1), "var": (m2, se2, n2),
                   "speed_ref": speed[ref].get(s, "—"), "speed_var": speed[var].get(s, "—"),
                   "diff": m2 - m1, "se": math.hypot(se1, se2) if n1 > 1 and n2 > 1 else math.nan}
            row["dof"] = _welch_dof(se1, n1, se2, n2) if math.isfinite(row["se"]) else math.nan
            if row["diff"] == 0.0 and row["se"] == 0.0:
                row.update(low=0.0, high=0.0, verdict="holds", note="one value on both sides, no spread")
            elif math.isfinite(row["se"]) and row["se"] > 0 and row["dof"] > 0:
                t = equivalence(row["diff"], row["se"], row["dof"], margin, alpha)
                row.update(low=t["low"], high=t["high"], verdict=t["verdict"], note="")
            else:
                row.update(low=math.nan, high=math.nan, verdict="undecided", note="fewer than two moving seeds")
            rows.append(row)
    return rows


def sorting_table(ds, reference: str | None = None, margin: float = MARGIN, alpha: float = ALPHA) -> str:
    """:func:`compare_sorting` as a Markdown table, with the rule above it."""
    rows = compare_sorting(ds, reference, margin, alpha)
    ref = variants(ds, reference)[1]

    def side(m, se, n):
        if not math.isfinite(m):
            return "—"
        return f"{m:.3f}" + (f" ± {se:.3f}" if math.isfinite(se) else "") + f" ({n})"

    level = round(100 * (1 - 2 * alpha))
    lines = [f"Steady d50,t / d50,b per sample, each seed averaged over the Theta at which it transports, mean ± 1 SE "
             f"over the seeds (their number in brackets), under {ref} and each other variant; the difference with "
             f"its two-sample SE (unpaired: each law settles its own bed) and its {level} % interval (Welch); the "
             f"sorting holds under the variant where that interval lies inside ±{margin:g} (two one-sided tests at "
             f"{100 * alpha:g} % each), fails where it lies wholly outside (the variant changes it beyond the "
             "margin; the sign says which way: negative, finer transport, a stronger sorting). One speed: d50,t / "
             "d50,b if every grain moved at one speed (Q_i ∝ V_i / d_i).", "",
             f"| variant | sigma_phi | {ref} | one speed | variant | one speed | difference | {level} % interval "
             "| verdict |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        diff = "—" if not math.isfinite(r["diff"]) else (f"{r['diff']:+.3f}" + (
            f" ± {r['se']:.3f}" if math.isfinite(r["se"]) else ""))
        interval = "—" if not math.isfinite(r["low"]) else f"[{r['low']:+.3f}, {r['high']:+.3f}]"
        verdict = f"**{r['verdict']}**" + (f" ({r['note']})" if r["note"] else "")
        lines.append(f"| {r['variant']} | {r['sigma_phi']:g} | {side(*r['ref'])} | {r['speed_ref']} | "
                     f"{side(*r['var'])} | {r['speed_var']} | {diff} | {interval} | {verdict} |")
    return "\n".join(lines)
