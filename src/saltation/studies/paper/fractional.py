"""The fractional transport rate of each size class: how much more (or less) a class moves than its share of the bed.

Per size class i (the bins of Fig. 5, ``diameter``, 0.1 phi wide) of a run that transports:

- q_i / Q: the share of the steady flux the class carries (``transport_fraction``, Eq. 14 summed over the
  class);
- f_i: the class's share of the bed weighted by V_i / d_i, as Eq. 14 weights the flux (``bed_area_fraction``):
  what q_i / Q would be if every grain moved at one speed, so that the 2D factor of Eq. 14 (0.885 d50,b at one
  speed for sigma_phi = 0.5) is not read as hiding;
- the fractional transport rate r_i = q_i / (f_i Q): 1 where the class moves as the bed's average grain, above 1
  where it is over-represented in transport, 0 where it stays in the bed. Against d_i / d50,b it is the
  hiding/exposure function of wind-blown sand.

Per cell (sigma_phi, Theta): r_i mean ± SE over the seeds that transport, for the classes that hold at least
:data:`MIN_GRAINS` mobile grains in every one of those seeds' beds (fewer make r_i a count of a handful of grains).
Two numbers summarise a cell, each per seed and then mean ± SE:

``crossover``
    the d_i / d50,b at which r_i falls through 1 (linear in log d between the two classes around it): the size
    that moves in proportion to its share; finer classes are enriched, coarser ones depleted;
``largest moving``
    the largest d_i / d50,b with r_i >= :data:`MOVING_RATE` (0.05): above it the classes hardly move.

    >>> from saltation.studies.paper.fractional import fractional_table  # doctest: +SKIP
    >>> print(fractional_table(["results/paper", "results/paper-onset"]))  # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np

from ...core.errors import SceneError
from .statistics import SEED, TRANSPORT_THRESHOLD, mean_se, steady_window, transports, with_seed
from .summaries import open_summaries

#: A class enters a cell's rates when each moving seed's bed holds at least this many of its grains.
MIN_GRAINS = 10
#: A class "moves" when its fractional rate r_i is at least this.
MOVING_RATE = 0.05


def crossover(x, r) -> float:
    """The x (d_i / d50,b, increasing) where r falls through 1 from above, interpolated linearly in log x; NaN when
    r never falls through 1."""
    x, r = np.asarray(x, float), np.asarray(r, float)
    for k in range(1, x.size):
        if r[k - 1] >= 1.0 > r[k]:
            lx0, lx1 = math.log(x[k - 1]), math.log(x[k])
            return math.exp(lx0 + (r[k - 1] - 1.0) / (r[k - 1] - r[k]) * (lx1 - lx0))
    return math.nan


def largest_moving(x, r, rate: float = MOVING_RATE) -> float:
    """The largest x with r >= ``rate`` (NaN when none)."""
    x, r = np.asarray(x, float), np.asarray(r, float)
    ok = r >= rate
    return float(x[ok].max()) if ok.any() else math.nan


def fractional_rates(source, threshold: float = TRANSPORT_THRESHOLD) -> dict:
    """``{(sigma_phi, Theta): {"x": d_i / d50,b, "rate", "rate_se", "seeds", "crossover": (mean, se, n),
    "largest": (mean, se, n)}}`` for every cell with a seed that transports (see the module docstring)."""
    ds = with_seed(open_summaries(source))
    for name in ("transport_fraction", "bed_area_fraction", "bed_grain_count"):
        if name not in ds:
            raise SceneError("summary", ds.attrs.get("campaign", "?"), f"expected {name} (the size classes of Fig. 5)")
    w = steady_window(ds)
    moving = transports(ds, threshold)
    out = {}
    for s in (float(v) for v in ds["sigma_phi"].values):
        for t in (float(v) for v in ds["shields"].values):
            cell = cell_rates(ds, s, t, w, moving)
            if cell is None:
                continue
            x, r = cell
            rate = np.nanmean(r, axis=0)
            se = (np.nanstd(r, axis=0, ddof=1) / math.sqrt(r.shape[0])) if r.shape[0] > 1 else np.full(x.size,
                                                                                                     math.nan)
            xs = [crossover(x, ri) for ri in r]
            ls = [largest_moving(x, ri) for ri in r]
            out[(s, t)] = {"x": x, "rate": rate, "rate_se": se, "seeds": int(r.shape[0]),
                           "crossover": mean_se(xs), "largest": mean_se(ls)}
    return out


def cell_rates(ds, sigma_phi: float, shields: float, window: str, moving):
    """The rates r_i of one cell: ``(x = d_i / d50,b, r[seed, class])`` over its seeds that transport (``moving``,
    :func:`.statistics.transports`) and the classes with :data:`MIN_GRAINS` grains in each of their beds; None
    when no seed transports or no class qualifies."""
    sel = {"sigma_phi": sigma_phi, "shields": shields}
    mov = moving.sel(**sel).transpose(SEED).values.astype(bool)
    if not mov.any():
        return None
    tf = ds["transport_fraction"].sel(**sel, window=window).transpose(SEED, "diameter").values[mov]
    af = ds["bed_area_fraction"].sel(**sel).transpose(SEED, "diameter").values[mov]
    cnt = ds["bed_grain_count"].sel(**sel).transpose(SEED, "diameter").values[mov]
    d50 = ds["d50_bed"].sel(**sel).transpose(SEED).values[mov]
    keep = np.all(np.nan_to_num(cnt) >= MIN_GRAINS, axis=0) & np.all(af > 0, axis=0)
    if not keep.any():
        return None
    with np.errstate(invalid="ignore", divide="ignore"):
        r = tf[:, keep] / af[:, keep]
    return ds["diameter"].values[keep] / float(np.nanmean(d50)), r


def _pm(m, se, n, digits=2):
    if not math.isfinite(m):
        return "—"
    return f"{m:.{digits}f}" + (f" ± {se:.{digits}f}" if math.isfinite(se) else "") + f" ({n})"


def fractional_table(source, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """The crossover and the largest moving size per cell, as Markdown (rows sigma_phi, columns Theta)."""
    res = fractional_rates(source, threshold)
    sig = sorted({k[0] for k in res})
    th = sorted({k[1] for k in res})
    head = "| sigma_phi \\ Theta | " + " | ".join(f"{t:g}" for t in th) + " |"
    rule = "|---|" + "---|" * len(th)
    lines = ["The fractional transport rate r_i = q_i / (f_i Q) of the size classes (f_i weighted by V_i / d_i, as "
             f"Eq. 14 weights the flux; classes with >= {MIN_GRAINS} grains in each moving seed's bed). The size at "
             "which r_i falls through 1 (finer classes enriched, coarser depleted), d_i / d50,b, mean ± SE over the "
             "moving seeds (their number):", "", head, rule]
    for s in sig:
        if s == 0.0:
            continue  # one class: no fractional rate
        lines.append(f"| {s:g} | " + " | ".join(_pm(*res[(s, t)]["crossover"]) if (s, t) in res else "—"
                                               for t in th) + " |")
    lines += ["", f"The largest d_i / d50,b that still moves (r_i >= {MOVING_RATE:g}), mean ± SE:", "", head, rule]
    for s in sig:
        if s == 0.0:
            continue
        lines.append(f"| {s:g} | " + " | ".join(_pm(*res[(s, t)]["largest"]) if (s, t) in res else "—"
                                               for t in th) + " |")
    return "\n".join(lines)


def fractional_figure(source, path, shields: float = 0.04, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """r_i against d_i / d50,b at one Theta, a line per sample with SE bars, on log-linear axes; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    res = fractional_rates(source, threshold)
    fig, ax = plt.subplots(figsize=(6, 4))
    for (s, t), r in sorted(res.items()):
        if s == 0.0 or not math.isclose(t, shields):
            continue
        ax.errorbar(r["x"], r["rate"], yerr=np.nan_to_num(r["rate_se"]), marker="o", ms=3, capsize=2,
                    label=f"sigma_phi = {s:g} ({r['seeds']} seeds)")
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_xlabel("d_i / d50,b")
    ax.set_ylabel("q_i / (f_i Q)")
    ax.set_title(f"fractional transport rate, Theta = {shields:g} (steady)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return str(path)
