"""d50,t(z) and q(z) of an ensemble, binned in height above the bed, with standard errors; the minimum test.

Measurements (Farrell et al. 2012, Aeolian Research 7, 51-61: a reversal of the grain-size trend in an
"inflection zone" 0.05-0.15 m above the bed; Yang et al. 2019; Xing 2007) show the median transported grain
size falling with height and then rising again. The paper's model shows no such minimum (Sec. 3.2, 4). This
module measures it on the steady window of every run that transports:

- heights h = z - z_b above the run's bed surface (``bed_surface_z``) are binned into :data:`BIN` = 2.5 mm
  bins from 0 to :data:`TOP` = 5 cm;
- per run and bin, d50,t of the bin is the flux-weighted mean of the node medians
  ``d50_transport_profile`` inside it (weights ``flux_profile``), and q of the bin is the mean flux density;
- per cell (every dimension but ``seed``), mean ± 1 SE over the seeds that transport, and the largest
  relative SE of d50,t over the bins (the resolution the ensemble reaches);
- the minimum test, decided by stated statistics on the per-seed profiles:

  * ``slope_upper``: the least-squares slope of d50,t over the bins from :data:`UPPER` = 2.5 cm to 5 cm,
    per seed, mean ± SE; a rise above 2.5 cm shows as a slope >= 2 SE above zero;
  * a quadratic a + b h + c h^2 fitted per seed to the bins from :data:`LOW` = 5 mm to 5 cm (above the
    steep near-bed drop), its coefficients averaged over the seeds: the curvature c ± SE and the vertex
    h* = -b / (2 c);
  * ``rise``: per seed, d50,t of the top 1 cm (4-5 cm) minus that of the bins within 5 mm of h*,
    mean ± SE.

  A cell has **a minimum at h*** when c > 2 SE, h* lies inside (LOW, TOP - 1 cm) and the rise is >= 2 SE;
  otherwise **no minimum up to 5 cm**, with the statistic that fails. h* is chosen on the same data as the
  rise (a selection that favours a rise); the curvature and the upper slope do not have that bias.

    >>> from saltation.campaign.height_profiles import minimum_table  # doctest: +SKIP
    >>> print(minimum_table(["runs/turbulence"]))  # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import math
import warnings
from pathlib import Path

import numpy as np

from .ensemble import SEED, TRANSPORT_THRESHOLD, mean_se, open_summaries, steady_window, transports, with_seed

#: Width of the height bins [m].
BIN = 2.5e-3
#: Top of the binned range [m].
TOP = 0.05
#: Bottom of the quadratic fit [m] (above the steep near-bed drop of d50,t).
LOW = 5e-3
#: Bottom of the upper-slope fit [m].
UPPER = 0.025
#: A statistic counts when it exceeds this many standard errors.
Z_MIN = 2.0


def bin_profile(z, zb, q, d50, bin_width=BIN, top=TOP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One run's profiles binned in height above the bed surface ``zb``: (bin centres h [m], q [m/s], d50,t [m]).

    d50,t of a bin is the q-weighted mean of the finite node values inside it (NaN where no flux); q of a bin
    is the mean of its nodes.
    """
    edges = np.arange(0.0, top + 0.5 * bin_width, bin_width)
    h = np.asarray(z, float) - zb
    q = np.asarray(q, float)
    d = np.asarray(d50, float)
    nb = edges.size - 1
    qb, db = np.full(nb, np.nan), np.full(nb, np.nan)
    idx = np.searchsorted(edges, h, side="right") - 1
    for b in range(nb):
        sel = idx == b
        if not sel.any():
            continue
        qb[b] = q[sel].mean()
        w = np.where(np.isfinite(d[sel]) & (q[sel] > 0), q[sel], 0.0)
        if w.sum() > 0:
            db[b] = float(np.sum(w * np.nan_to_num(d[sel])) / w.sum())
    return 0.5 * (edges[:-1] + edges[1:]), qb, db


def _slope(h, y, lo, hi):
    sel = (h >= lo) & (h <= hi) & np.isfinite(y)
    return float(np.polyfit(h[sel], y[sel], 1)[0]) if sel.sum() >= 3 else math.nan


def _quadratic(h, y, lo, hi):
    sel = (h >= lo) & (h <= hi) & np.isfinite(y)
    return np.polyfit(h[sel], y[sel], 2) if sel.sum() >= 4 else np.full(3, np.nan)


def minimum_test(h, profiles) -> dict:
    """The minimum test on per-seed binned profiles ``profiles`` (seeds x bins, d50,t in m) at bin centres ``h``."""
    p = np.atleast_2d(np.asarray(profiles, float))
    slopes = [_slope(h, row, UPPER, TOP) for row in p]
    coef = np.array([_quadratic(h, row, LOW, TOP) for row in p]).reshape(-1, 3)  # c, b, a per seed
    (c, c_se, n), (b, _, _) = mean_se(coef[:, 0]), mean_se(coef[:, 1])
    vertex = -b / (2.0 * c) if math.isfinite(c) and c != 0 else math.nan
    top = (h >= TOP - 0.01) & (h <= TOP)
    rises = []
    if math.isfinite(vertex):
        near = np.abs(h - vertex) <= 5e-3
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a seed without flux in a range: NaN, left out below
            rises = [np.nanmean(row[top]) - np.nanmean(row[near]) for row in p] if near.any() else []
    s, s_se, _ = mean_se(slopes)
    r, r_se, _ = mean_se(rises)

    def z(m, se):
        return m / se if math.isfinite(m) and math.isfinite(se) and se > 0 else math.nan

    zc, zr, zs = z(c, c_se), z(r, r_se), z(s, s_se)
    inside = math.isfinite(vertex) and LOW < vertex < TOP - 0.01
    minimum = bool(zc >= Z_MIN and inside and zr >= Z_MIN)
    if minimum:
        why = f"curvature {zc:.1f} SE, vertex inside, rise above it {zr:.1f} SE"
    elif not (zc >= Z_MIN):
        why = f"curvature {zc:.1f} SE < {Z_MIN:g}"
    elif not inside:
        why = f"vertex at {vertex * 100:.1f} cm, outside {LOW * 100:g}-{(TOP - 0.01) * 100:g} cm"
    else:
        why = f"rise above the vertex {zr:.1f} SE < {Z_MIN:g}"
    return {"n": n, "slope_upper": s, "slope_upper_se": s_se, "z_slope": zs, "curvature": c,
            "curvature_se": c_se, "z_curvature": zc, "vertex": vertex, "rise": r, "rise_se": r_se, "z_rise": zr,
            "minimum": minimum, "why": why}


def cell_profiles(source, threshold: float = TRANSPORT_THRESHOLD) -> list[dict]:
    """Per cell of the summary (every dimension of ``run_complete`` but ``seed``): the labels, the bin centres,
    q and d50,t mean ± SE over the seeds that transport, the largest relative SE of d50,t, and the minimum
    test (:func:`minimum_test`)."""
    ds = with_seed(open_summaries(source))
    w = steady_window(ds)
    moving = transports(ds, threshold)
    dims = [d for d in ds["run_complete"].dims if d != SEED]
    out = []
    for combo in itertools.product(*(ds[d].values for d in dims)):
        where = dict(zip(dims, combo))
        cell = ds.sel(where)
        mov = moving.sel(where).values
        qs, ds_ = [], []
        h = None
        for k in np.flatnonzero(mov):
            run = cell.isel({SEED: int(k)})
            h, qb, db = bin_profile(ds["z"].values, float(run["bed_surface_z"]),
                                    run["flux_profile"].sel(window=w).values,
                                    run["d50_transport_profile"].sel(window=w).values)
            qs.append(qb)
            ds_.append(db)
        label = {d: (v.item() if hasattr(v, "item") else v) for d, v in where.items()}
        if not qs:
            out.append({"cell": label, "n": 0, "runs": int(mov.size)})
            continue
        qs, ds_ = np.array(qs), np.array(ds_)
        stats_q = [mean_se(qs[:, b]) for b in range(qs.shape[1])]
        stats_d = [mean_se(ds_[:, b]) for b in range(ds_.shape[1])]
        dm = np.array([s[0] for s in stats_d])
        dse = np.array([s[1] for s in stats_d])
        out.append({"cell": label, "n": int(len(qs)), "runs": int(mov.size), "h": h,
                    "q": np.array([s[0] for s in stats_q]), "q_se": np.array([s[1] for s in stats_q]),
                    "d50": dm, "d50_se": dse, "d50_per_seed": ds_,
                    "largest_relative_se": float(np.nanmax(dse / dm)) if np.isfinite(dse).any() else math.nan,
                    "test": minimum_test(h, ds_)})
    return out


def _label(cell):
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in cell.items())


def minimum_table(source, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """:func:`cell_profiles` as a Markdown table: per cell the seeds, the resolution, the three statistics and
    the verdict."""
    lines = ["| cell | seeds moving | largest SE of d50,t (0-5 cm) | slope 2.5-5 cm [um/cm] | curvature (z) | "
             "vertex h* [cm] | rise 4-5 cm over h* [um] | d50,t(z) |", "|---|---|---|---|---|---|---|---|"]
    for r in cell_profiles(source, threshold):
        if not r["n"]:
            lines.append(f"| {_label(r['cell'])} | 0/{r['runs']} | — | — | — | — | — | no transport |")
            continue
        t = r["test"]

        def pm(m, se, scale, digits=1):
            if not math.isfinite(m):
                return "—"
            return f"{m * scale:+.{digits}f}" + (f" ± {se * scale:.{digits}f}" if math.isfinite(se) else "")

        zc = f"{t['z_curvature']:+.1f}" if math.isfinite(t["z_curvature"]) else "n/a"
        verdict = (f"**minimum at {t['vertex'] * 100:.1f} cm** ({t['why']})" if t["minimum"]
                   else f"no minimum up to {TOP * 100:g} cm ({t['why']})")
        lines.append(f"| {_label(r['cell'])} | {r['n']}/{r['runs']} | {r['largest_relative_se'] * 100:.1f} % | "
                     f"{pm(t['slope_upper'], t['slope_upper_se'], 1e6 / 100)} | {zc} | "
                     + (f"{t['vertex'] * 100:.1f}" if math.isfinite(t["vertex"]) else "—") + " | "
                     f"{pm(t['rise'], t['rise_se'], 1e6)} | {verdict} |")
    return "\n".join(lines)


def profile_figure(source, path, threshold: float = TRANSPORT_THRESHOLD, group: str = "variant"):
    """d50,t(h) and q(h), mean ± 1 SE, one column per cell of the dimensions other than ``group`` (one line per
    value of ``group``, e.g. the variants none / langevin), written to ``path`` (PNG or PDF)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in cell_profiles(source, threshold) if r["n"]]
    panels = {}
    for r in rows:
        key = tuple((k, v) for k, v in r["cell"].items() if k != group)
        panels.setdefault(key, []).append(r)
    fig, axes = plt.subplots(2, len(panels), figsize=(5 * len(panels), 8), squeeze=False, sharey=True)
    for j, (key, members) in enumerate(panels.items()):
        top, bottom = axes[0, j], axes[1, j]
        for r in members:
            name = str(r["cell"].get(group, "ensemble"))
            hh = r["h"] * 100
            ok = np.isfinite(r["d50"])
            top.errorbar(r["d50"][ok] * 1e6, hh[ok], xerr=r["d50_se"][ok] * 1e6, fmt="o-", ms=3, capsize=2,
                         label=f"{name} ({r['n']} seeds)")
            qq = np.where(r["q"] > 0, r["q"], np.nan)
            bottom.errorbar(qq, hh, xerr=r["q_se"], fmt="o-", ms=3, capsize=2, label=name)
            if r["test"]["minimum"]:
                top.axhline(r["test"]["vertex"] * 100, ls=":", lw=1)
        title = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in key)
        top.set_title(title, fontsize="small")
        top.set_xlabel("d$_{50,t}$ of the flux at height h [µm]")
        bottom.set_xlabel("flux density q [m/s]")
        bottom.set_xscale("log")
        top.legend(fontsize="small")
        bottom.legend(fontsize="small")
    for ax in axes[:, 0]:
        ax.set_ylabel("height above the bed surface h [cm]")
    fig.suptitle("Steady d$_{50,t}$(h) and q(h), mean ± 1 SE over the seeds that transport "
                 f"({BIN * 1e3:g} mm bins)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
