"""Which choices move the results: the variants of a campaign against its reference, in units of the seed noise.

A campaign with a ``[variants]`` section (``sensitivity.toml``) has a dimension ``variant``; its first
variant is the reference (the package's defaults). For every other variant and every cell of the other
dimensions (one (sigma_phi, Theta)), :func:`compare` gives, from the statistics over the seeds
(:mod:`saltation.studies.paper.statistics`):

- the onset fractions k/n of the reference and of the variant, and Fisher's exact test of the
  2 x 2 table (transport or not, reference or variant): the onset *moves* when its two-sided
  p < 0.05. Three seeds a side never get there (0/3 against 3/3 gives p = 0.1); five a side do
  for 0/5 against 5/5 (p = 0.008) and 0/5 against 4/5 (p = 0.048);
- the steady flux rho_p Q, mean over all seeds (no transport counted as zero), its difference
  variant - reference and that difference in units of its standard error,
  ``z = diff / sqrt(se_ref^2 + se_var^2)`` (the two-sample error: the variants that settle their own
  bed share no bed with the reference, and for the others the unpaired error is the conservative one);
- the steady flux rho_p Q over the moving seeds and the steady d50,t over the moving seeds, the
  same way.

A difference *moves the result* when ``|z| > 2`` (:data:`DECISIVE`); two equal values with no
spread (no transport on either side, or the one diameter of a monodisperse sample) do not move
it; with fewer than two seeds on either side there is no standard error and no verdict.

>>> import numpy as np, xarray as xr
>>> q = np.array([[[0.03, 0.031, 0.029], [0.04, 0.041, 0.039]]])          # (cell, variant, seed)
>>> ds = xr.Dataset({"scaled_flux": (("shields", "variant", "seed", "window"), q[..., None] * np.ones(1)),
...                  "mass_flux": (("shields", "variant", "seed", "window"), q[..., None] * np.ones(1)),
...                  "d50_transport": (("shields", "variant", "seed", "window"), np.full((1, 2, 3, 1), 2e-4)),
...                  "run_complete": (("shields", "variant", "seed"), np.ones((1, 2, 3)))},
...                 coords={"shields": [0.04], "variant": ["defaults", "other"], "seed": [1, 2, 3],
...                         "window": ["steady"]})
>>> row = compare(ds)[0]
>>> row["variant"], round(row["flux_diff"], 4), round(row["flux_z"], 1), row["flux_moves"]
('other', 0.01, 12.2, True)
>>> row["onset_p"], row["onset_moves"], row["d50_moves"]   # 3/3 on both sides; equal d50 without spread
(1.0, False, False)
"""

from __future__ import annotations

import math

import numpy as np

from ...core.errors import SceneError
from .statistics import mean_all, mean_moving, onset, steady_window

#: |difference| / its standard error above which a variant moves a result
DECISIVE = 2.0
VARIANT = "variant"


def _z(diff, se):
    return diff / se if se > 0 and math.isfinite(se) else math.nan


def variants(ds, reference: str | None = None) -> tuple[list[str], str]:
    """The variants of a summary with a dimension ``variant`` and the reference among them (``reference``, or the
    first); a SceneError naming the summary or the reference otherwise."""
    if VARIANT not in ds.dims:
        raise SceneError("summary", ds.attrs.get("campaign", "?"), "expected a campaign with a [variants] section "
                                                                   "(a dimension variant)")
    names = [str(v) for v in ds[VARIANT].values]
    ref = names[0] if reference is None else reference
    if ref not in names:
        raise SceneError("reference", ref, f"expected one of the variants {', '.join(names)}")
    return names, ref


def compare(ds, reference: str | None = None) -> list[dict]:
    """One row per (variant other than ``reference``, cell): onset fractions, flux and d50,t differences and
    their z (see the module docstring). ``reference`` defaults to the first variant."""
    names, ref = variants(ds, reference)
    from scipy.stats import fisher_exact

    w = steady_window(ds)
    on = onset(ds)
    flux = mean_all(ds, "mass_flux")
    moving = mean_moving(ds, "mass_flux")
    d50 = mean_moving(ds, "d50_transport")
    cell_dims = [d for d in on["onset_fraction"].dims if d != VARIANT]
    cells = [{}]
    for d in cell_dims:
        cells = [dict(c, **{d: v.item()}) for c in cells for v in ds[d].values]
    rows = []
    for var in names:
        if var == ref:
            continue
        for cell in cells:
            def pick(obj, v, window=True):
                sel = dict(cell, **{VARIANT: v})
                if window and "window" in obj.dims:
                    sel["window"] = w
                return float(obj.sel(sel))

            row = {"variant": var, **cell}
            for tag, o in (("ref", ref), ("var", var)):
                row[f"onset_{tag}"] = (int(pick(on["seeds_transporting"], o, False)),
                                       int(pick(on["seeds_complete"], o, False)))
                row[f"flux_{tag}"], row[f"flux_se_{tag}"] = pick(flux.mean, o), pick(flux.se, o)
                row[f"moving_{tag}"], row[f"moving_se_{tag}"] = pick(moving.mean, o), pick(moving.se, o)
                row[f"d50_{tag}"], row[f"d50_se_{tag}"] = pick(d50.mean, o), pick(d50.se, o)
            (k1, n1), (k2, n2) = row["onset_ref"], row["onset_var"]
            row["onset_p"] = float(fisher_exact([[k1, n1 - k1], [k2, n2 - k2]]).pvalue) if n1 and n2 else math.nan
            row["onset_moves"] = bool(row["onset_p"] < 0.05) if math.isfinite(row["onset_p"]) else None
            for q in ("flux", "moving", "d50"):
                diff = row[f"{q}_var"] - row[f"{q}_ref"]
                se = math.hypot(row[f"{q}_se_ref"], row[f"{q}_se_var"])
                row[f"{q}_diff"], row[f"{q}_se"], row[f"{q}_z"] = diff, se, _z(diff, se)
                if diff == 0.0 and se == 0.0:
                    row[f"{q}_moves"] = False  # equal, without spread
                else:
                    row[f"{q}_moves"] = bool(abs(row[f"{q}_z"]) > DECISIVE) if math.isfinite(row[f"{q}_z"]) else None
            rows.append(row)
    return rows


def _pm(x, se, scale, digits):
    if not math.isfinite(x):
        return "—"
    return f"{x * scale:.{digits}f}" + (f" ± {se * scale:.{digits}f}" if math.isfinite(se) else "")


def _verdict(moves, z):
    if moves is None:
        return "(no SE)"
    if not math.isfinite(z):
        return "equal"
    return f"{'**moves**' if moves else 'within noise'} (z = {z:+.1f})"


def sensitivity_table(ds, reference: str | None = None) -> str:
    """:func:`compare` as a Markdown table: per variant and cell, the onset fractions, rho_p Q [g/m/s] (mean over
    all seeds ± 1 SE) and d50,t [um] (mean over the moving seeds ± 1 SE) of the reference and the variant, and
    whether the variant moves each beyond twice the standard error of the difference."""
    rows = compare(ds, reference)
    if not rows:
        return "(no variant besides the reference)"
    cell_dims = [k for k in rows[0] if k not in ("variant",) and not any(
        k.startswith(p) for p in ("onset_", "flux_", "moving_", "d50_"))]
    ref = reference or str(ds[VARIANT].values[0])
    cols = ["variant", *cell_dims, f"onset {ref} → variant (Fisher p)", f"rho_p Q all seeds: {ref} → variant [g/m/s]",
            "ΔQ all seeds", "ΔQ moving seeds", f"d50,t moving: {ref} → variant [um]", "Δd50,t"]
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for r in rows:
        on = (f"{r['onset_ref'][0]}/{r['onset_ref'][1]} → {r['onset_var'][0]}/{r['onset_var'][1]}"
              + (f" (p = {r['onset_p']:.2f}{', **moves**' if r['onset_moves'] else ''})"
                 if math.isfinite(r["onset_p"]) else ""))
        lines.append("| " + " | ".join([r["variant"], *(f"{r[d]:g}" if isinstance(r[d], float) else str(r[d])
                                                          for d in cell_dims), on,
                                         _pm(r["flux_ref"], r["flux_se_ref"], 1e3, 1) + " → " +
                                         _pm(r["flux_var"], r["flux_se_var"], 1e3, 1),
                                         _pm(r["flux_diff"], r["flux_se"], 1e3, 1) + " " +
                                         _verdict(r["flux_moves"], r["flux_z"]),
                                         _pm(r["moving_diff"], r["moving_se"], 1e3, 1) + " " +
                                         _verdict(r["moving_moves"], r["moving_z"]),
                                         _pm(r["d50_ref"], r["d50_se_ref"], 1e6, 1) + " → " +
                                         _pm(r["d50_var"], r["d50_se_var"], 1e6, 1),
                                         _pm(r["d50_diff"], r["d50_se"], 1e6, 1) + " " +
                                         _verdict(r["d50_moves"], r["d50_z"])]) + " |")
    n = int(np.nanmax(onset(ds)["seeds_complete"].values)) if ds.sizes.get("seed") else 1
    lines += ["", f"Seeds per cell and variant: up to {n}. Δ: variant - {ref} ± the standard error of the difference "
                  f"(sqrt(SE_ref^2 + SE_variant^2)); **moves**: |Δ| > {DECISIVE:g} SE; the onset moves when Fisher's "
                  "exact test of the two onset fractions gives p < 0.05; (no SE): fewer than two seeds on a side."]
    return "\n".join(lines)
