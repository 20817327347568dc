"""Does a small domain change the outcome near the onset? The near-onset cells run in a domain 4 times longer
(``campaigns/domain-long*.toml``: 10 cm, 6,000 mobile and 400 fixed grains, the same bed depth and fixed row)
against the same cells of the paper ensemble (2.5 cm, 1,500 + 100 grains).

:func:`domain_summary` puts the two side by side as the two variants of one summary, ``paper domain`` (the
reference) and ``4x longer``, over the cells the long runs hold, and :func:`domain_table` compares them as
:mod:`.sensitivity` compares a campaign's variants: per cell, the onset fractions k/n with Fisher's exact test
(the long domain's beds are beds of their own, so the comparison is unpaired), and the steady flux and d50,t
with the standard error of their difference. A longer domain holds more grains that can start the bed, and
an impact travels farther before it re-enters, so if the small domain mattered the onset fractions would rise
with the domain.

Five long beds against three to eight short ones decide little in one cell: Fisher's test cannot reach p < 0.05
unless the fractions differ by most of their range. :func:`pooled_onset` asks the question once over all the
cells, the stratified exact test of one effect of the domain in every cell: given each cell's margins (how many
beds of each domain, how many moved in all), the number of long beds that moved is hypergeometric under "the
domain makes no difference"; their sum over the cells, the statistic, has the convolution of those laws, and
the two-sided p sums the sums as likely as the one seen or less (Fisher's rule, stratified; the exact
conditional form of the Cochran-Mantel-Haenszel test).

What a longer domain should do if the onset were a matter of where on the bed a start happens: a bed L times
longer is L paper domains side by side, and it moves if any of them does, with probability 1 - (1 - p)^L for a
paper domain's p. :func:`pooled_onset` gives, beside the count expected under no effect, the count this
independent-segments reading expects, with the paper domain's onset fraction k/n of each cell for p (a reading,
not a test: it takes p as known).

    saltation campaign domain-size results/paper results/paper-onset --long results/domain-long \\
        results/domain-long-crystal results/domain-long-wide
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from ...core.errors import SceneError
from .sensitivity import compare, sensitivity_table
from .statistics import SEED, with_seed
from .summaries import open_summaries

#: the variants of :func:`domain_summary`: the reference first
SHORT, LONG = "paper domain", "4x longer"
#: what the comparison reads of each summary (``domain_length``: for :func:`length_ratio`, where both hold it)
KEEP = ("scaled_flux", "mass_flux", "d50_transport", "run_complete", "domain_length")
CELL = ("sigma_phi", "shields")


def _cells(ds) -> xr.Dataset:
    ds = with_seed(ds)
    missing = [d for d in CELL if d not in ds.dims]
    if missing:
        raise SceneError("summary", ds.attrs.get("campaign", "?"),
                         f"expected a campaign over sigma_phi and Theta (it has no dimension {', '.join(missing)})")
    return ds[[v for v in KEEP if v in ds]]


def domain_summary(short, long) -> xr.Dataset:
    """One summary with a dimension ``variant`` (:data:`SHORT`, :data:`LONG`) over the cells (sigma_phi, Theta)
    where ``long`` holds a complete run; ``short`` must hold every such cell (a SceneError names the one it
    lacks). Seeds are joined by value; a seed one side lacks counts as not run there."""
    s, lg = _cells(open_summaries(short)), _cells(open_summaries(long))
    if ("domain_length" in s) != ("domain_length" in lg):  # only one side says its length
        s, lg = s.drop_vars("domain_length", errors="ignore"), lg.drop_vars("domain_length", errors="ignore")
    done = lg["run_complete"].fillna(0).sum(SEED) > 0
    cells = [(float(a), float(b)) for a in lg["sigma_phi"].values for b in lg["shields"].values
             if bool(done.sel(sigma_phi=a, shields=b))]
    if not cells:
        raise SceneError("--long", str(long), "expected at least one complete run")
    short_done = s["run_complete"].fillna(0).sum(SEED) > 0
    for a, b in cells:
        if a not in s["sigma_phi"].values or b not in s["shields"].values \
                or not bool(short_done.sel(sigma_phi=a, shields=b)):
            raise SceneError("DIR", str(short), f"expected the cell sigma_phi = {a:g}, Theta = {b:g} of the long runs "
                                                "(a complete run of it)")
    sig = sorted({a for a, _ in cells})
    th = sorted({b for _, b in cells})
    s = s.sel(sigma_phi=sig, shields=th)
    lg = lg.sel(sigma_phi=sig, shields=th)
    both = xr.concat([s, lg], dim=xr.DataArray([SHORT, LONG], dims="variant", name="variant"), join="outer")
    keep = xr.zeros_like(both["run_complete"], dtype=bool)
    for a, b in cells:
        keep.loc[{"sigma_phi": a, "shields": b}] = True
    return both.assign(run_complete=both["run_complete"].fillna(0).where(keep, 0.0))


def domain_rows(short, long, summary=None) -> list[dict]:
    """:func:`.sensitivity.compare` of :func:`domain_summary` (``summary``, where it is built already), only the
    cells the long runs hold."""
    rows = compare(summary if summary is not None else domain_summary(short, long), SHORT)
    return [r for r in rows if r["onset_var"][1] > 0]


def length_ratio(summary) -> float:
    """L_long / L_short of a :func:`domain_summary`: the ratio of its two variants' domain lengths
    (``domain_length`` of their members; NaN where the summaries do not hold it, or a variant holds more than
    one length)."""
    if "domain_length" not in summary:
        return math.nan
    lengths = []
    for variant in (SHORT, LONG):
        v = summary["domain_length"].sel(variant=variant).values
        v = np.unique(v[np.isfinite(v)])
        if v.size != 1:
            return math.nan
        lengths.append(float(v[0]))
    return lengths[1] / lengths[0]


def pooled_onset(rows, segments: float = math.nan) -> dict:
    """The stratified exact test of the onset over ``rows`` (:func:`domain_rows`; see the module docstring):
    ``observed``, the long beds that moved, summed over the cells; ``expected``, its mean under no effect of the
    domain; ``p``, the two-sided exact p; ``cells``, how many cells inform it (those whose beds did not all move
    or all stay: the others have one possible table). ``p`` is NaN when no cell informs it. With ``segments``
    (L_long / L_short), ``segments_expected``: the long beds expected to move if each were that many paper domains
    igniting independently, sum of n_long (1 - (1 - k_ref / n_ref)^segments) (NaN without it)."""
    from scipy.stats import hypergeom

    law = np.ones(1)
    observed, expected, cells = 0, 0.0, 0
    side_by_side = 0.0
    for r in rows:
        (k_ref, n_ref), (k_long, n_long) = r["onset_ref"], r["onset_var"]
        if n_ref + n_long == 0:  # a cell with no complete bed on either side says nothing
            continue
        side_by_side += n_long * (1.0 - (1.0 - k_ref / n_ref) ** segments) if n_ref else math.nan
        moved, beds = k_ref + k_long, n_ref + n_long
        observed += k_long
        lo = max(0, moved - n_ref)
        support = np.arange(lo, min(moved, n_long) + 1)
        pmf = hypergeom(beds, moved, n_long).pmf(support)  # long beds that moved, given the cell's margins
        expected += float(np.dot(support, pmf))
        cells += len(support) > 1
        law = np.convolve(np.concatenate([np.zeros(lo), pmf]), law)
    side = {"segments_expected": side_by_side if math.isfinite(segments) else math.nan}
    if not cells:
        return {"observed": observed, "expected": expected, "p": math.nan, "cells": 0} | side
    here = law[observed]
    p = float(min(1.0, law[law <= here * (1 + 1e-7)].sum()))
    return {"observed": observed, "expected": expected, "p": p, "cells": cells} | side


def domain_table(short, long) -> str:
    """:func:`domain_rows` as Markdown (:func:`.sensitivity.sensitivity_table`'s columns) with a line that counts
    the cells whose onset moves."""
    ds = domain_summary(short, long)
    rows = domain_rows(short, long, ds)
    shown = {_row_line(r) for r in rows}
    lines = [ln for ln in sensitivity_table(ds, SHORT).split("\n")
             if not ln.startswith(f"| {LONG} |") or any(ln.startswith(c) for c in shown)]
    moved = [r for r in rows if r["onset_moves"]]
    up = sum(r["onset_var"][0] / r["onset_var"][1] > r["onset_ref"][0] / r["onset_ref"][1] for r in rows)
    ratio = length_ratio(ds)
    pooled = pooled_onset(rows, ratio)
    beds = sum(r["onset_var"][1] for r in rows)
    lines += ["", f"The onset moves (Fisher p < 0.05) in {len(moved)} of {len(rows)} cells; the longer domain's onset "
                  f"fraction is the higher in {up} of the {len(rows)}."]
    if pooled["cells"]:
        lines.append(f"Over all the cells (the stratified exact test, {pooled['cells']} cells informative): "
                     f"{pooled['observed']} of the {beds} long beds moved, {pooled['expected']:.1f} expected if the "
                     f"domain made no difference, p = {pooled['p']:.2g}"
                     + (f"; {pooled['segments_expected']:.1f} if a long bed were {ratio:g} paper domains side by "
                        f"side, each igniting on its own with the paper domain's onset fraction."
                        if math.isfinite(pooled["segments_expected"]) else "."))
    return "\n".join(lines)


def _row_line(r) -> str:
    """The start of ``r``'s line in :func:`.sensitivity.sensitivity_table`: the variant, then the cell's values in
    the row's own order of keys, as that table writes them."""
    cell = [k for k in r if k in ("sigma_phi", "shields")]
    return f"| {LONG} | " + "".join(f"{r[k]:g} | " for k in cell)


def domain_axes(short, long):
    """The Figure of :func:`domain_figure`, not saved: per cell (the long runs' cells, in the table's order), the
    onset fraction of the paper domain and of the longer one with their exact 95 % intervals (Clopper-Pearson), and
    the side-by-side reading 1 - (1 - k/n)^L of the paper domain's fraction (:func:`pooled_onset`)."""
    from ...viz.style import figure, styled
    from .verdicts import binomial_interval

    ds = domain_summary(short, long)
    rows = domain_rows(short, long, ds)
    ratio = length_ratio(ds)
    x = np.arange(len(rows))
    with styled():
        fig = figure(max(5.0, 0.7 * len(rows) + 2.0), 3.9)
        ax = fig.subplots()
        for tag, label, dx, marker in (("onset_ref", SHORT, -0.12, "o"), ("onset_var", LONG, 0.12, "s")):
            k = np.array([r[tag][0] for r in rows], float)
            n = np.array([r[tag][1] for r in rows], float)
            ci = np.array([binomial_interval(int(a), int(b)) for a, b in zip(k, n)])
            f = k / n
            ax.errorbar(x + dx, f, yerr=[f - ci[:, 0], ci[:, 1] - f], marker=marker, ls="none", capsize=2,
                        label=f"{label} (k of n beds, exact 95 %)")
        if math.isfinite(ratio):
            p = np.array([r["onset_ref"][0] / r["onset_ref"][1] for r in rows])
            ax.plot(x + 0.12, 1.0 - (1.0 - p) ** ratio, ls="none", marker="_", ms=14, color="0.3",
                    label=f"{ratio:g} paper domains side by side")
        ax.set_xticks(x, [f"{r['sigma_phi']:g}\n{r['shields']:g}" for r in rows])
        ax.set_xlabel("sigma_phi / Theta")
        ax.set_ylabel("onset fraction")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize="small", loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False)
    return fig


def domain_figure(short, long, path) -> str:
    """:func:`domain_axes` saved to ``path``; returns it."""
    from ...viz.style import styled

    with styled():
        fig = domain_axes(short, long)
        fig.savefig(path)
    return str(path)
