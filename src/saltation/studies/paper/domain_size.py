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

    saltation campaign domain-size results/paper results/paper-onset --long results/domain-long \\
        results/domain-long-crystal results/domain-long-wide
"""

from __future__ import annotations

import xarray as xr

from ...core.errors import SceneError
from .sensitivity import compare, sensitivity_table
from .statistics import SEED, with_seed
from .summaries import open_summaries

#: the variants of :func:`domain_summary`: the reference first
SHORT, LONG = "paper domain", "4x longer"
#: what the comparison reads of each summary
KEEP = ("scaled_flux", "mass_flux", "d50_transport", "run_complete")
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
    lines += ["", f"The onset moves (Fisher p < 0.05) in {len(moved)} of {len(rows)} cells; the longer domain's onset "
                  f"fraction is the higher in {up} of the {len(rows)}."]
    return "\n".join(lines)


def _row_line(r) -> str:
    """The start of ``r``'s line in :func:`.sensitivity.sensitivity_table`: the variant, then the cell's values in
    the row's own order of keys, as that table writes them."""
    cell = [k for k in r if k in ("sigma_phi", "shields")]
    return f"| {LONG} | " + "".join(f"{r[k]:g} | " for k in cell)
