"""d50,t(z) and q(z) of an ensemble, binned in height above the bed, with standard errors; the minimum test.

Measurements (Farrell et al. 2012, Aeolian Research 7, 51-61: a reversal of the grain-size trend in an
"inflection zone" 0.05-0.15 m above the bed; Yang et al. 2019; Xing 2007) show the median transported grain
size falling with height and then rising again. The paper's model shows no such minimum (Sec. 3.2, 4). This
module measures it on the steady window of every run that transports:

- heights h = z - z_b above the run's bed surface (``bed_surface_z``) are binned into :data:`BIN` = 2.5 mm
  bins from 0 to :data:`TOP` = 5 cm;
- per run and bin, d50,t of the bin is the flux-weighted mean of the node medians
  ``d50_transport_profile`` inside it (weights ``flux_profile``), and q of the bin is the mean flux density;
- per cell (every dimension but ``seed``), mean ± 1 SE over the seeds that transport, the largest
  relative SE of d50,t over the bins, the height up to which every bin has a relative SE below
  :data:`RESOLVED` = 5 % (:func:`resolved_height`: the resolution the ensemble reaches) and the number of
  seeds with flux in the top bin;
- the minimum test (:func:`minimum_test`), decided on the per-seed profiles: h_min is the bin between
  :data:`LOW` = 5 mm and 4 cm where the seeds' mean d50,t is lowest; seed by seed, with the height chosen
  on the other seeds (leave one out: no seed picks its own noise), the *rise* (d50,t of the top cm,
  4-5 cm, minus that within one bin of h_min) and the *fall* (d50,t below 5 mm minus the same); a
  **minimum at h_min** when both exceed Student's one-sided 2.5 % critical value over the seeds
  (4.30 for 3 seeds, 2.78 for 5), otherwise **no minimum up to 5 cm**, with the statistic that fails.
  Beside it, ``slope_upper``: the least-squares slope of d50,t over the upper half of the range (2.5 cm to
  5 cm), per seed, mean ± SE. The range's top is a parameter (``top``, ``--top`` of the command): Farrell et
  al.'s inflection zone lies at 5-15 cm, above the default.

    >>> from saltation.studies.paper.height_profiles import minimum_table  # doctest: +SKIP
    >>> print(minimum_table(["runs/turbulence"]))  # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import math
import warnings
from pathlib import Path

import numpy as np

from scipy import stats

from .profiles import efold_height, layer_integral
from .statistics import SEED, TRANSPORT_THRESHOLD, complete, mean_se, steady_window, transports, with_seed
from .summaries import open_summaries

#: Width of the height bins [m].
BIN = 2.5e-3
#: Top of the binned range [m].
TOP = 0.05
#: Bottom of the quadratic fit [m] (above the steep near-bed drop of d50,t).
LOW = 5e-3
#: q(z): the share of Q above this height over the bed [m], and the range of the e-folding fit of q [m] (as
#: finding 4 of findings.py).
UPPER_SHARE = 0.02
EFOLD = (0.02, 0.06)
#: One-sided significance level of the minimum test (Student's t over the seeds).
ALPHA = 0.025
#: The relative standard error of d50,t below which a bin counts as resolved.
RESOLVED = 0.05


def resolved_height(h, d50, d50_se, limit: float = RESOLVED, bin_width: float = BIN) -> float:
    """The height [m] up to which d50,t is resolved: the top edge of the highest bin such that every bin from the
    bed up to it has a relative SE below ``limit``; 0 when the lowest bin has not.

    >>> resolved_height(np.array([1.25e-3, 3.75e-3, 6.25e-3]), np.array([1.0, 1.0, 1.0]), np.array([0.01, 0.04, 0.2]))
    0.005
    """
    ok = np.asarray(d50_se, float) < limit * np.asarray(d50, float)  # NaN (no flux, one seed) counts as unresolved
    bad = np.flatnonzero(~ok)
    k = int(bad[0]) if bad.size else ok.size
    return float(h[k - 1] + 0.5 * bin_width) if k else 0.0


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


def _argmin_height(h, rows, search):
    """The bin of ``search`` where the mean of ``rows`` (seeds x bins) is smallest; NaN when none is finite."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # bins without flux in every seed: NaN, skipped
        mean = np.nanmean(rows[:, search], axis=0)
    if not np.isfinite(mean).any():
        return math.nan
    return float(h[search][int(np.nanargmin(mean))])


def _mean_in(row, sel):
    vals = row[sel]
    vals = vals[np.isfinite(vals)]
    return float(vals.mean()) if vals.size else math.nan


def minimum_test(h, profiles, top: float = TOP) -> dict:
    """The minimum test on per-seed binned profiles ``profiles`` (seeds x bins, d50,t in m) at bin centres ``h``.

    The minimum's height h_min is the bin from :data:`LOW` to ``top`` - 1 cm where the seeds' mean profile is
    lowest. Seed by seed, with the height chosen on the *other* seeds (leave one out, so that a seed's noise does
    not pick its own minimum), the rise is d50,t over the top centimetre (4-5 cm for the default top) minus d50,t
    within one bin of that
    height, and the fall is d50,t below LOW minus the same. Both are tested with Student's t over the seeds,
    one-sided at 2.5 % (the critical value t_0.975 with n - 1 degrees of freedom: 4.30 for 3 seeds, 2.78 for 5): a
    minimum when both exceed it. ``slope_upper`` (d50,t over the upper half of the range, per seed, mean ± SE) is
    reported beside it.
    """
    p = np.atleast_2d(np.asarray(profiles, float))
    p = p[np.isfinite(p).any(axis=1)]
    n = p.shape[0]
    search = (h >= LOW) & (h <= top - 0.01)
    upper = (h >= top - 0.01) & (h <= top)
    below = h < LOW
    h_min = _argmin_height(h, p, search) if n else math.nan
    rises, falls = [], []
    if n >= 2:
        for k in range(n):
            hk = _argmin_height(h, np.delete(p, k, axis=0), search)
            if not math.isfinite(hk):
                continue
            near = np.abs(h - hk) <= BIN * 1.01
            rises.append(_mean_in(p[k], upper) - _mean_in(p[k], near))
            falls.append(_mean_in(p[k], below) - _mean_in(p[k], near))
    s, s_se, _ = mean_se([_slope(h, row, top / 2, top) for row in p])
    r, r_se, nr = mean_se(rises)
    f, f_se, nf = mean_se(falls)

    def t(m, se):
        return m / se if math.isfinite(m) and math.isfinite(se) and se > 0 else math.nan

    tr, tf, ts = t(r, r_se), t(f, f_se), t(s, s_se)
    crit = float(stats.t.ppf(1.0 - ALPHA, max(nr, 2) - 1))
    minimum = bool(nr >= 3 and tr >= crit and tf >= crit)
    if n < 3:
        why = f"{n} seed{'' if n == 1 else 's'} that transport: at least 3 are needed"
    elif nr < 3:
        why = f"{nr} seed{'' if nr == 1 else 's'} with flux in the range: at least 3 are needed"
    elif minimum:
        why = f"rise above h_min t = {tr:.1f}, fall below it t = {tf:.1f}, both >= {crit:.2f}"
    elif not tr >= crit:
        why = f"rise above h_min t = {tr:.1f} < {crit:.2f}"
    else:
        why = f"fall from the bed to h_min t = {tf:.1f} < {crit:.2f}"
    return {"n": n, "h_min": h_min, "rise": r, "rise_se": r_se, "t_rise": tr, "fall": f, "fall_se": f_se,
            "t_fall": tf, "critical_t": crit, "slope_upper": s, "slope_upper_se": s_se, "t_slope": ts,
            "minimum": minimum, "why": why}


def cell_profiles(source, threshold: float = TRANSPORT_THRESHOLD, top: float = TOP) -> list[dict]:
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
        runs = int(complete(ds).sel(where).values.sum())
        qs, ds_, shares, efolds = [], [], [], []
        h = None
        for k in np.flatnonzero(mov):
            run = cell.isel({SEED: int(k)})
            zb = float(run["bed_surface_z"])
            qz = run["flux_profile"].sel(window=w).values
            h, qb, db = bin_profile(ds["z"].values, zb, qz, run["d50_transport_profile"].sel(window=w).values,
                                    top=top)
            qs.append(qb)
            ds_.append(db)
            shares.append(layer_integral(ds["z"].values, qz, zb + UPPER_SHARE, float(ds["z"].values[-1]))
                          / float(run["total_flux"].sel(window=w)))
            efolds.append(efold_height(ds["z"].values - zb, qz, EFOLD[0], EFOLD[1]))
        label = {d: (v.item() if hasattr(v, "item") else v) for d, v in where.items()}
        if not qs:
            out.append({"cell": label, "n": 0, "runs": runs})
            continue
        qs, ds_ = np.array(qs), np.array(ds_)
        stats_q = [mean_se(qs[:, b]) for b in range(qs.shape[1])]
        stats_d = [mean_se(ds_[:, b]) for b in range(ds_.shape[1])]
        dm = np.array([s[0] for s in stats_d])
        dse = np.array([s[1] for s in stats_d])
        out.append({"cell": label, "n": int(len(qs)), "runs": runs, "h": h,
                    "q": np.array([s[0] for s in stats_q]), "q_se": np.array([s[1] for s in stats_q]),
                    "d50": dm, "d50_se": dse, "d50_per_seed": ds_,
                    "largest_relative_se": float(np.nanmax(dse / dm)) if np.isfinite(dse).any() else math.nan,
                    "resolved_to": resolved_height(h, dm, dse),
                    "seeds_with_flux": np.isfinite(ds_).sum(axis=0),
                    "share_above": mean_se(shares), "efold": mean_se(efolds),
                    "layers": {lay: mean_se([_mean_in(row, (h >= lay[0]) & (h < lay[1])) for row in ds_])
                               for lay in layers_of(top)},
                    "test": minimum_test(h, ds_, top)})
    return out


def layers_of(top: float = TOP) -> tuple:
    """The height layers [m] whose mean d50,t the table reports: the bed layer (0 to LOW), 1-3 cm, 3 cm to the top."""
    return ((0.0, LOW), (0.01, 0.03), (0.03, top))


def _label(cell):
    return ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in cell.items())


def minimum_table(source, threshold: float = TRANSPORT_THRESHOLD, top: float = TOP) -> str:
    """:func:`cell_profiles` as a Markdown table: per cell the seeds, the resolution, the three statistics and
    the verdict."""
    cm = top * 100
    lines = [f"| cell | seeds moving | largest SE of d50,t (0-{cm:g} cm) | SE < {RESOLVED * 100:g} % up to [cm] | "
             f"seeds with flux at {(top - BIN / 2) * 100:g} cm | slope {cm / 2:g}-{cm:g} cm [um/cm] | "
             f"h_min [cm] | rise {cm - 1:g}-{cm:g} cm over h_min [um] (t) | fall from below 5 mm to h_min [um] (t) | "
             "d50,t(z) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    rows = cell_profiles(source, threshold, top)
    for r in rows:
        if not r["n"]:
            lines.append(f"| {_label(r['cell'])} | 0/{r['runs']} | — | — | — | — | — | — | — | no transport |")
            continue
        t = r["test"]

        def pm(m, se, scale, digits=1):
            if not math.isfinite(m):
                return "—"
            return f"{m * scale:+.{digits}f}" + (f" ± {se * scale:.{digits}f}" if math.isfinite(se) else "")

        def tt(x):
            return f" (t = {x:.1f})" if math.isfinite(x) else ""

        verdict = (f"**minimum at {t['h_min'] * 100:.1f} cm** ({t['why']})" if t["minimum"]
                   else f"no minimum up to {top * 100:g} cm ({t['why']})")
        res = r["largest_relative_se"]
        lines.append(f"| {_label(r['cell'])} | {r['n']}/{r['runs']} | "
                     + (f"{res * 100:.1f} %" if math.isfinite(res) else "—") + " | "
                     f"{r['resolved_to'] * 100:.2f} | {int(r['seeds_with_flux'][-1])}/{r['n']} | "
                     f"{pm(t['slope_upper'], t['slope_upper_se'], 1e6 / 100)} | "
                     + (f"{t['h_min'] * 100:.2f}" if math.isfinite(t["h_min"]) else "—") + " | "
                     f"{pm(t['rise'], t['rise_se'], 1e6)}{tt(t['t_rise'])} | "
                     f"{pm(t['fall'], t['fall_se'], 1e6)}{tt(t['t_fall'])} | {verdict} |")
    lines += ["", f"q(z) per cell, mean ± SE over the seeds that transport: the share of Q above "
                  f"{UPPER_SHARE * 100:g} cm over the bed, and the e-folding height of q fitted over "
                  f"{EFOLD[0] * 100:g}-{EFOLD[1] * 100:g} cm:", "",
              "| cell | seeds moving | share of Q above 2 cm [%] | e-folding height [mm] |", "|---|---|---|---|"]
    for r in rows:
        if r["n"]:
            (sh, sh_se, _), (ef, ef_se, _) = r["share_above"], r["efold"]
            lines.append(f"| {_label(r['cell'])} | {r['n']}/{r['runs']} | {_num(sh, sh_se, 100)} | "
                         f"{_num(ef, ef_se, 1e3)} |")
    lay = layers_of(top)
    lines += ["", "d50,t per layer of height above the bed (the mean of a seed's bins in the layer), mean ± SE over "
                  "the seeds that transport [um]:", "",
              "| cell | seeds moving | " + " | ".join(f"{a * 100:g}-{b * 100:g} cm" for a, b in lay) + " |",
              "|---|---|" + "---|" * len(lay)]
    for r in rows:
        if r["n"]:
            lines.append(f"| {_label(r['cell'])} | {r['n']}/{r['runs']} | "
                         + " | ".join(_num(*r["layers"][x][:2], 1e6) for x in lay) + " |")
    return "\n".join(lines)


def _num(m, se, scale, digits=1):
    if not math.isfinite(m):
        return "—"
    return f"{m * scale:.{digits}f}" + (f" ± {se * scale:.{digits}f}" if math.isfinite(se) else "")


def profile_figure(source, path, threshold: float = TRANSPORT_THRESHOLD, group: str = "variant", top: float = TOP):
    """d50,t(h) and q(h), mean ± 1 SE, one column per cell of the dimensions other than ``group`` (one line per
    value of ``group``, e.g. the variants none / langevin), written to ``path`` (PNG or PDF)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in cell_profiles(source, threshold, top) if r["n"]]
    panels = {}
    for r in rows:
        key = tuple((k, v) for k, v in r["cell"].items() if k != group)
        panels.setdefault(key, []).append(r)
    fig, axes = plt.subplots(2, len(panels), figsize=(5 * len(panels), 8), squeeze=False, sharey=True)
    for j, (key, members) in enumerate(panels.items()):
        ax_d, ax_q = axes[0, j], axes[1, j]
        for r in members:
            name = str(r["cell"].get(group, "ensemble"))
            hh = r["h"] * 100
            ok = np.isfinite(r["d50"])
            ax_d.errorbar(r["d50"][ok] * 1e6, hh[ok], xerr=r["d50_se"][ok] * 1e6, fmt="o-", ms=3, capsize=2,
                         label=f"{name} ({r['n']} seeds)")
            qq = np.where(r["q"] > 0, r["q"], np.nan)
            ax_q.errorbar(qq, hh, xerr=r["q_se"], fmt="o-", ms=3, capsize=2, label=name)
            if r["test"]["minimum"]:
                ax_d.axhline(r["test"]["h_min"] * 100, ls=":", lw=1)
        title = ", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}" for k, v in key)
        ax_d.set_title(title, fontsize="small")
        ax_d.set_xlabel("d$_{50,t}$ of the flux at height h [µm]")
        ax_q.set_xlabel("flux density q [m/s]")
        ax_q.set_xscale("log")
        ax_d.legend(fontsize="small")
        ax_q.legend(fontsize="small")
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
