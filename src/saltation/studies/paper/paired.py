"""Two settings of one switch on the same beds, compared seed by seed: ``saltation campaign paired DIR --dim NAME``.

A campaign that sweeps a dimension with two values (``flow.mixing_length.absolute_wind`` false / true in
``campaigns/mixing-abs.toml``) runs every bed under both, so the differences are paired: the bed-to-bed scatter
cancels. Per cell (the other dimensions but the seed), for the second value minus the first:

- ``Q``: the steady total flux, over the seeds that transport under both, relative to the first value's mean;
- ``d50t``: the steady d50,t, the same seeds, relative;
- ``onset``: the onset fraction under each value, and the difference of the fractions over the seeds complete
  under both (its SE from the paired indicator differences).

Pooled over Theta (``shields``, :data:`POOL`), per value of the other dimensions: each seed's differences (as
above, relative to each cell's first-value mean) averaged over the Theta cells where any seed has one, with only
the seeds that have one in every such cell (so that every seed's mean is over the same cells), then the same
test over the seeds. A seed's bed is the same at every Theta, so its cells are not independent: the seed, not
the cell, is the unit of the pooled test (n = the seeds, not the cells). Each undecided verdict says how many
seeds would decide it (:func:`.verdicts.seeds_to_decide_equivalence`, at the effect and scatter measured).

Each difference gets its 90 % interval from two one-sided tests (:func:`.verdicts.paired_equivalence`) and a
verdict against its margin (:data:`MARGINS`, the same as the sleeping grains' study of docs/accuracy.md: Q ±5 %,
d50,t ±3 %, onset ±0.1), stated before any run.

    >>> from saltation.studies.paper.paired import paired_table  # doctest: +SKIP
    >>> print(paired_table("results/mixing-abs", "absolute_wind"))  # doctest: +SKIP
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from ...core.errors import SceneError
from .statistics import SEED, TRANSPORT_THRESHOLD, complete, steady_window, transports, with_seed
from .summaries import open_summaries
from .verdicts import paired_equivalence, seeds_to_decide_equivalence

#: metric -> margin (relative to the first value's mean for Q and d50,t; absolute for the onset fraction)
MARGINS = {"Q": 0.05, "d50t": 0.03, "onset": 0.1}
#: the dimension pooled over, seed by seed, in the rows "all ..." (:func:`paired_cells`)
POOL = "shields"


def paired_cells(source, dim: str, threshold: float = TRANSPORT_THRESHOLD) -> dict:
    """``{"values": (a, b), "cells": [{"cell": {...}, "Q": test, "d50t": test, "onset": test, "onset_a", "onset_b",
    "n": pairs}, ...]}``; each test is :func:`.verdicts.paired_equivalence` of b - a (relative where the margin
    is), with ``low`` / ``high`` its 90 % interval."""
    ds = with_seed(open_summaries(source))
    if dim not in ds.dims or ds.sizes[dim] != 2:
        raise SceneError("--dim", dim, "expected a dimension of the summary with two values "
                                       f"(it has {', '.join(d for d in ds.dims if d != SEED)})")
    w = steady_window(ds)
    a_val, b_val = (v.item() for v in ds[dim].values)
    moving, done = transports(ds, threshold), complete(ds)
    q = ds["total_flux"].sel(window=w)
    d50 = ds["d50_transport"].sel(window=w)
    others = [d for d in moving.dims if d not in (dim, SEED)]
    cells = []
    for values in itertools.product(*(ds[d].values for d in others)):
        cell = {d: v.item() for d, v in zip(others, values)}

        def pick(arr, v):
            return arr.sel(**cell, **{dim: v}).transpose(SEED).values

        ma, mb = pick(moving, a_val).astype(bool), pick(moving, b_val).astype(bool)
        ca, cb = pick(done, a_val).astype(bool), pick(done, b_val).astype(bool)
        both = ma & mb
        row = {"cell": cell, "n": int(both.sum()), "seed_differences": {}}
        for name, arr in (("Q", q), ("d50t", d50)):
            xa, xb = pick(arr, a_val), pick(arr, b_val)
            ref = float(np.mean(xa[both])) if both.any() else math.nan
            row["seed_differences"][name] = np.where(both, (xb - xa) / ref, np.nan) if ref > 0 else \
                np.full(both.shape, np.nan)
            if not (ref > 0):
                row[name] = {"mean": math.nan, "low": math.nan, "high": math.nan, "verdict": "undecided", "n": 0}
                continue
            row[name] = paired_equivalence(xb[both] / ref, xa[both] / ref, MARGINS[name])
        pair = ca & cb
        row["onset_a"] = (int(ma[ca].sum()), int(ca.sum()))
        row["onset_b"] = (int(mb[cb].sum()), int(cb.sum()))
        row["onset"] = paired_equivalence(mb[pair].astype(float), ma[pair].astype(float), MARGINS["onset"])
        row["seed_differences"]["onset"] = np.where(pair, mb.astype(float) - ma.astype(float), np.nan)
        cells.append(row)
    pooled = []
    if POOL in others:
        rest = [d for d in others if d != POOL]
        for values in itertools.product(*(ds[d].values for d in rest)):
            group = {d: v.item() for d, v in zip(rest, values)}
            members = [r for r in cells if all(r["cell"][d] == v for d, v in group.items())]
            row = {"cell": group, "over": POOL}
            for name in ("Q", "d50t", "onset"):
                per_cell = np.array([r["seed_differences"][name] for r in members])
                used = np.isfinite(per_cell).any(axis=1)  # the cells where some seed has a difference
                per_cell = per_cell[used]
                # only the seeds with a difference in every one of those cells, so that each seed's mean is
                # over the same Theta values (a seed that moves at fewer of them would weigh the others less)
                full = np.isfinite(per_cell).all(axis=0) if per_cell.size else np.zeros(per_cell.shape[1], bool)
                per_seed = np.where(full, per_cell.mean(axis=0) if per_cell.size else np.nan, np.nan)
                row[name] = paired_equivalence(per_seed, np.zeros_like(per_seed), MARGINS[name])
                row[name]["cells"] = int(used.sum())
                row[name]["left_out"] = int((np.isfinite(per_cell).any(axis=0) & ~full).sum()) if per_cell.size else 0
            row["n"] = row["Q"]["n"]
            pooled.append(row)
    return {"values": (a_val, b_val), "dim": dim, "cells": cells, "pooled": pooled}


def _test(t: dict, scale: float = 100.0, unit: str = " %", digits: int = 1) -> str:
    if not math.isfinite(t.get("mean", math.nan)):
        return "—"
    if t.get("n", 0) >= 2 and t["mean"] == 0.0 and t.get("se") == 0.0:
        return f"identical in all {t['n']} pairs"
    iv = (f" [{t['low'] * scale:+.{digits}f}, {t['high'] * scale:+.{digits}f}]"
          if math.isfinite(t.get("low", math.nan)) else "")
    more = ""
    if t["verdict"] == "undecided" and t.get("n", 0) >= 2 and t.get("se", 0) > 0:
        need = seeds_to_decide_equivalence(t["mean"], t["se"] * math.sqrt(t["n"]), t["margin"])
        more = f" (~{need} seeds)" if need else " (no seed count)"
    return f"{t['mean'] * scale:+.{digits}f}{unit}{iv} {t['verdict']}{more}"


def paired_table(source, dim: str, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """:func:`paired_cells` as Markdown."""
    res = paired_cells(source, dim, threshold)
    a, b = res["values"]
    lines = [f"{dim} = {b} against {a}, paired by seed: the difference ({b} - {a}), its 90 % interval and the "
             f"verdict against the margin (Q ±{MARGINS['Q'] * 100:g} %, d50,t ±{MARGINS['d50t'] * 100:g} % of the "
             f"{a} mean, over the seeds that transport under both; onset ±{MARGINS['onset']:g}):", "",
             "| cell | pairs moving | Q | d50,t | onset " + f"{a} / {b}" + " | onset difference |",
             "|---|---|---|---|---|---|"]
    for r in res["cells"]:
        cell = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in r["cell"].items())
        oa, ob = r["onset_a"], r["onset_b"]
        lines.append(f"| {cell} | {r['n']} | {_test(r['Q'])} | {_test(r['d50t'])} | {oa[0]}/{oa[1]} / {ob[0]}/{ob[1]} "
                     f"| {_test(r['onset'], 1.0, '', 2)} |")
    def pooled(t, *fmt):
        if not t["cells"]:
            return "—"
        out = f"{_test(t, *fmt)} over {t['cells']} cells, {t['n']} seeds"
        return out + (f" ({t['left_out']} left out)" if t["left_out"] else "")

    for r in res["pooled"]:
        cell = ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in r["cell"].items())
        lines.append(f"| {cell}, all {r['over']} (seed means) | {r['n']} seeds | {pooled(r['Q'])} | "
                     f"{pooled(r['d50t'])} | | {pooled(r['onset'], 1.0, '', 2)} |")
    lines += ["", "(~N seeds): the seeds at which an undecided verdict would be decided, at the effect and scatter "
              "measured. The rows \"all\" average each seed's differences over the cells where any seed has one, "
              "with only the seeds that have one in every such cell (the others left out), so that the seed, "
              "whose bed is the same in every cell, is the unit of the test."]
    return "\n".join(lines)
