"""The paper's findings (docs/physics.md, end), measured on a campaign summary and decided by a stated statistic.

Each finding of Campmans & Wijnberg (2022) becomes a few numbers computed from
``summary.nc`` alone, and a verdict decided by a rule stated beside it. Whether a member
transports is decided once, in :mod:`.statistics` (steady Q* > 1e-4), and so is what a mean
over seeds and its standard error (SE) are.

With several seeds (a summary with a dimension ``seed``, or several combined) every verdict
is decided by the ensemble, in units of the standard errors:

- a claim that something *does not depend* on a parameter ("hardly", "alike") agrees when
  the means (over the moving seeds) are consistent with one common value: the chi-square
  sum_i (m_i - m_w)^2 / SE_i^2 about their 1/SE^2-weighted mean m_w, summed over the
  groups compared, has a p-value >= :data:`P_MIN` = 0.05;
- a claim that something *rises or falls* agrees when the change exceeds :data:`Z_MIN` = 2
  standard errors, and for a monotone trend no step between neighbours goes the other
  way by 2 SE or more;
- the onset (Theta = 0.01) is decided by onset fractions: a cell transports when more
  than half of its seeds do.

Beside that rule (``agree``), each finding carries a ``verdict`` (holds, fails or undecided) decided by a
named ``test`` against a ``margin`` stated before it (:data:`MARGIN_Q`, :data:`MARGIN_LAYER`), and
``seeds_to_decide`` for an undecided one: F1 by two one-sided tests of each sample's Q against the mean over
the samples within +-10 % (the scatter of a seed pooled over the cells), F4 by the same test of the absolute
flux in each layer (0-5 mm, 5-10 mm, 1-2 cm), F5 by the exact 95 % interval of each onset fraction against
one half; F2 by its fall and, paired by seed (the same bed at every Theta), each Theta's d50,t at sigma_phi = 0.5
within +-5 % of the seed's own mean over Theta; F3 by its rule. ``findings_table`` shows both.

Only cells with at least two moving seeds (so with an SE) enter an SE-based test. With one
seed (no SE) the single-seed rules of the earlier version apply: size tolerances, stated
in each verdict.

1. *Total Q depends on Theta but hardly on sigma_phi*: chi-square of the steady Q over
   sigma_phi at each Theta (single seed: its coefficient of variation < 20 %), the growth
   of Q over the Theta range (>= 2 SE; single seed: > 3x), and every sample transporting
   from Theta = 0.02 on.
2. *d50,t falls as sigma_phi grows and hardly depends on Theta*: d50,t / d50,b (steady) per
   sigma_phi, averaged over Theta >= 0.02, falls from the first to the last sigma_phi by
   >= 2 SE with no rise of 2 SE between neighbours (from sigma_phi = 0 on; single seed: no
   rise above 0.02); at sigma_phi = 0.5 the chi-square of d50,t over Theta (single seed:
   spread < 15 %).
3. *d50,t falls with height, fastest near the bed*: per seed at sigma_phi = 0.5, Theta =
   0.04, the excess of the drop of d50,t(z) over the first cm above the bed surface over its
   change (either way) from 1 to 3 cm; agree when its mean is >= 2 SE above zero (single
   seed: above zero).
4. *q(z) is alike for all sigma_phi in the lowest ~2 cm and decays faster above for larger
   sigma_phi*: per seed at Theta = 0.04, the share of Q between the bed surface and 2 cm
   above it (the integral of q(z), linear between nodes, from exactly there to exactly
   there) and the e-folding height of q(z) fitted over 2-6 cm; chi-square of the shares over
   sigma_phi (single seed: within 0.2), and the e-folding height falling over sigma_phi as
   in 2 (single seed: no rise above 10 % of its largest value).
5. *At Theta = 0.01 only sigma_phi = 0.5 transports*: the onset fractions at Theta = 0.01;
   agree when sigma_phi = 0.5 transports in more than half of its seeds and every other
   sigma_phi in less than half.

    >>> from saltation.studies.paper.findings import findings_table  # doctest: +SKIP
    >>> print(findings_table(["runs/paper", "runs/paper-onset"]))  # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr
from scipy import stats

from .profiles import efold_height, layer_integral
from .statistics import (SEED, TRANSPORT_THRESHOLD, mean_all, mean_moving, mean_se, number, onset, steady_window,
                         transports, with_seed)
from .summaries import open_summaries
from .verdicts import (binomial_interval, equivalence, fraction_verdict, group_equivalence, seeds_to_decide_equivalence,
                       seeds_to_decide_fraction)

#: A change counts when it exceeds this many standard errors.
Z_MIN = 2.0
#: Means are consistent with one value when the chi-square about it has at least this p-value.
P_MIN = 0.05
#: A cell transports when more than this fraction of its seeds do.
MAJORITY = 0.5
#: The equivalence margins, stated before any test (docs/reproduction.md, The verdicts): F1, each sample's steady
#: Q within +-10 % of the mean over the samples at each Theta; F4, each sample's flux in each layer above the
#: bed (0-5 mm, 5-10 mm, 1-2 cm) within +-10 % of the mean over the samples; F2, below.
MARGIN_Q = 0.10
MARGIN_LAYER = 0.10
#: F2: d50,t at sigma_phi = 0.5 at each Theta within +-5 % of its mean over Theta, paired by seed
MARGIN_D50 = 0.05
#: F4's layers above the bed surface [m]
LAYERS = ((0.0, 0.005), (0.005, 0.01), (0.01, 0.02))


def _seed_values(da, moving, **sel):
    """The values of ``da`` at ``sel`` of the seeds that transport there (a 1-D array)."""
    v = da.sel(**sel).values
    m = moving.sel(**sel).values
    return np.asarray(v, float)[np.asarray(m, bool)]


def _pooled(groups) -> tuple[float, int]:
    """The relative scatter of a seed about its group's mean, pooled over ``groups`` (those with >= 2 values):
    ``(s, dof)`` with ``s^2 = sum (x / m_g - 1)^2 / sum (n_g - 1)``."""
    dev2, dof = 0.0, 0
    for g in groups:
        g = np.asarray(g, float)
        g = g[np.isfinite(g)]
        if g.size >= 2:
            dev2 += float(np.sum((g / g.mean() - 1.0) ** 2))
            dof += g.size - 1
    return (math.sqrt(dev2 / dof), dof) if dof else (math.nan, 0)


def _combine(verdicts) -> str:
    """``fails`` if one fails, ``holds`` if all hold, else ``undecided``."""
    verdicts = list(verdicts)
    if "fails" in verdicts:
        return "fails"
    return "holds" if verdicts and all(v == "holds" for v in verdicts) else "undecided"


def _nearest(values, x):
    values = np.asarray(values, float)
    return float(values[np.argmin(np.abs(values - x))])


def homogeneity(means, ses) -> tuple[float, int, float]:
    """(chi-square, degrees of freedom, p-value) of ``means`` with standard errors ``ses`` about their
    1/SE^2-weighted mean; only pairs with a finite mean and a finite SE > 0 count. (0, 0, 1) for fewer than 2."""
    m = np.asarray(means, float)
    s = np.asarray(ses, float)
    ok = np.isfinite(m) & np.isfinite(s) & (s > 0)
    m, s = m[ok], s[ok]
    if m.size < 2:
        return 0.0, 0, 1.0
    w = 1.0 / s**2
    chi2 = float(np.sum(w * (m - np.sum(w * m) / np.sum(w)) ** 2))
    dof = int(m.size - 1)
    return chi2, dof, float(stats.chi2.sf(chi2, dof))


def zscore(diff: float, se: float) -> float:
    """``diff / se``; for se = 0: 0 when diff = 0, else +-inf; NaN when either is not finite."""
    if not (math.isfinite(diff) and math.isfinite(se)):
        return math.nan
    if se == 0:
        return 0.0 if diff == 0 else math.copysign(math.inf, diff)
    return diff / se


def falls(values, ses) -> dict:
    """Does the sequence ``values`` (standard errors ``ses``) fall? Over its finite entries: ``z_rise``, the
    largest rise between neighbours in SE (negative when every step falls), and ``z_fall``, the fall from the
    first to the last in SE; ``agree`` when z_fall >= Z_MIN and z_rise < Z_MIN."""
    v = np.asarray(values, float)
    s = np.asarray(ses, float)
    ok = np.isfinite(v) & np.isfinite(s)
    v, s = v[ok], s[ok]
    if v.size < 2:
        return {"z_rise": math.nan, "z_fall": math.nan, "agree": False, "n": int(v.size)}
    rises = [zscore(b - a, math.hypot(sa, sb)) for a, b, sa, sb in zip(v, v[1:], s, s[1:])]
    z_fall = zscore(v[0] - v[-1], math.hypot(s[0], s[-1]))
    z_rise = max(rises)
    return {"z_rise": z_rise, "z_fall": z_fall, "agree": bool(z_fall >= Z_MIN and z_rise < Z_MIN), "n": int(v.size)}


def _pm(mean, se, fmt=".2f", scale=1.0):
    if not math.isfinite(mean):
        return "—"
    return f"{mean * scale:{fmt}}" + (f" ± {se * scale:{fmt}}" if math.isfinite(se) else "")


def _z(z):
    if math.isnan(z):
        return "n/a"
    return f"{z:.1f} SE" if math.isfinite(z) else f"{'' if z > 0 else '-'}inf SE"


def measure(source, threshold: float = TRANSPORT_THRESHOLD) -> list[dict]:
    """The findings as dicts: ``finding``, ``measured`` (text), ``agree`` (bool), ``why`` (the rule),
    ``statistic`` (what decided, with its value, as text) and ``values`` (those numbers).

    ``source``: a campaign folder, a ``summary.nc``, a Dataset, or a list of them (combined along ``seed``).
    """
    ds = with_seed(open_summaries(source))
    w = steady_window(ds)
    sig = [float(s) for s in ds["sigma_phi"].values]
    th = [float(t) for t in ds["shields"].values]
    on = onset(ds, threshold)
    frac = on["onset_fraction"].transpose("sigma_phi", "shields").values
    ensemble = int(on["seeds_complete"].max()) >= 2
    moving = transports(ds, threshold)
    cell_on = frac > MAJORITY if ensemble else frac >= 1
    out = []

    Qe = mean_moving(ds, ds["total_flux"].sel(window=w, drop=True), threshold)
    Qm = Qe.mean.transpose("sigma_phi", "shields").values
    Qs = Qe.se.transpose("sigma_phi", "shields").values

    # 1. Q against Theta and sigma_phi
    from_002 = [j for j in range(len(th)) if th[j] >= 0.02 - 1e-9]
    still = [f"sigma_phi = {sig[i]:g} up to Theta = {max(th[j] for j in from_002 if not cell_on[i, j]):g}"
             for i in range(len(sig)) if any(not cell_on[i, j] for j in from_002)]
    still_text = ("; transport in at most half of the seeds for " if ensemble else "; no transport for ") \
        + ", ".join(still) if still else ""
    if ensemble:
        usable = cell_on & np.isfinite(Qs) & (Qs > 0)
        cols = [j for j in range(len(th)) if usable[:, j].sum() >= 2]
        chi2 = dof = 0
        for j in cols:
            c, d, _ = homogeneity(Qm[usable[:, j], j], Qs[usable[:, j], j])
            chi2, dof = chi2 + c, dof + d
        p = float(stats.chi2.sf(chi2, dof)) if dof else math.nan
        cv = float(np.mean([np.std(Qm[usable[:, j], j]) / np.mean(Qm[usable[:, j], j]) for j in cols])) \
            if cols else math.nan

        def theta_mean(j):
            k = usable[:, j]
            return float(np.mean(Qm[k, j])), float(math.sqrt(np.sum(Qs[k, j] ** 2)) / k.sum())

        if cols:
            (lo, slo), (hi, shi) = theta_mean(cols[0]), theta_mean(cols[-1])
            z_grow = zscore(hi - lo, math.hypot(slo, shi))
        else:
            lo = hi = z_grow = math.nan
        agree = bool(cols and p >= P_MIN and z_grow >= Z_MIN and not still)
        # the verdict: equivalence of the samples' Q within +-MARGIN_Q at each Theta (two one-sided tests, the
        # scatter of a seed pooled over every cell), and the growth with Theta; the onset is finding 5's
        Qall = ds["total_flux"].sel(window=w, drop=True)
        cells = {j: [_seed_values(Qall, moving, sigma_phi=sig[i], shields=th[j]) for i in range(len(sig))
                     if usable[i, j]] for j in cols}
        scatter = _pooled([g for gs in cells.values() for g in gs])
        eq = {j: group_equivalence(cells[j], MARGIN_Q, scatter=scatter) for j in cols}
        worst = max((max(abs(r["low"]), abs(r["high"])) for e in eq.values() for r in e["groups"]), default=math.nan)
        eq_verdict = _combine(e["verdict"] for e in eq.values())
        grow = "holds" if z_grow >= Z_MIN else "fails" if z_grow <= -Z_MIN else "undecided"
        verdict = _combine([eq_verdict, grow]) if cols else "undecided"
        need = [e["seeds"] for e in eq.values() if e["verdict"] == "undecided"]
        span = f"Theta = {th[cols[0]]:g}...{th[cols[-1]]:g}" if cols else "no Theta with two sigma_phi of >= 2 " \
                                                                           "moving seeds"
        out.append({
            "finding": "total Q depends on Theta but hardly on sigma_phi",
            "measured": f"mean Q of the moving seeds over sigma_phi: chi2 = {chi2:.1f} for {dof} dof (p = {p:.2g}) "
                        f"about the weighted mean at each {span}, a spread of {cv:.0%} (coefficient of variation); "
                        f"Q grows {hi / lo:.1f}x over that range ({_z(z_grow)})" + still_text,
            "agree": agree,
            "why": f"agree when every sample transports (in more than half of its seeds) from Theta = 0.02 on, the "
                   f"sigma_phi means are consistent with one value at each Theta (chi-square p >= {P_MIN}) and Q "
                   f"grows over the Theta range by >= {Z_MIN:g} SE",
            "statistic": f"chi-square over sigma_phi p = {p:.2g}; growth with Theta {_z(z_grow)}",
            "verdict": verdict,
            "test": f"two one-sided tests at 5 % each (90 % interval) of each sample's Q against the mean over the "
                    f"samples at each {span}, the scatter of a seed pooled over the cells ({scatter[0]:.1%}, "
                    f"{scatter[1]} dof); growth of Q over the range >= {Z_MIN:g} SE",
            "margin": f"+-{MARGIN_Q:.0%}; the widest 90 % interval reaches {worst:.1%}",
            "seeds_to_decide": (None if any(n is None for n in need) else max(need)) if need else None,
            "values": {"chi2": chi2, "dof": dof, "p": p, "cv": cv, "growth": hi / lo, "z_growth": z_grow,
                       "still": still, "scatter": scatter[0], "scatter_dof": scatter[1], "widest": worst,
                       "equivalence": {th[j]: e["verdict"] for j, e in eq.items()}}})
    else:
        cols = [j for j in range(len(th)) if cell_on[:, j].sum() >= 2]
        cv = float(np.mean([np.std(Qm[cell_on[:, j], j]) / np.mean(Qm[cell_on[:, j], j]) for j in cols])) \
            if cols else math.nan
        lo = float(np.mean(Qm[cell_on[:, cols[0]], cols[0]])) if cols else math.nan
        hi = float(np.mean(Qm[cell_on[:, -1], -1])) if cell_on[:, -1].any() else math.nan
        agree = bool(cols and cv < 0.2 and hi / lo > 3 and not still)
        span = f"Theta = {th[cols[0]]:g}...{th[-1]:g}" if cols else "no Theta with two transporting sigma_phi"
        out.append({
            "finding": "total Q depends on Theta but hardly on sigma_phi",
            "measured": f"where there is transport, Q varies over sigma_phi by {cv:.0%} (coefficient of variation, "
                        f"mean over {span}), while the mean Q grows {hi / lo:.1f}x over that Theta range" + still_text,
            "agree": agree,
            "why": "one seed: agree when every sample transports from Theta = 0.02 on, and the spread over sigma_phi "
                   "(< 20 %) is far below the growth with Theta (> 3x)",
            "statistic": f"coefficient of variation over sigma_phi {cv:.0%}; growth {hi / lo:.1f}x",
            "values": {"cv": cv, "growth": hi / lo, "still": still}})

    # 2. d50,t against sigma_phi and Theta (members that transport; cells averaged over Theta >= 0.02)
    ratio = ds["d50_transport"].sel(window=w, drop=True) / ds["d50_bed"]
    Re = mean_moving(ds, ratio, threshold)
    Rm = Re.mean.transpose("sigma_phi", "shields").values
    Rs = Re.se.transpose("sigma_phi", "shields").values
    s_lo, s_hi = _nearest(sig, 0.1), _nearest(sig, 0.5)
    i_lo, i_hi = sig.index(s_lo), sig.index(s_hi)
    dm = ds["d50_transport"].sel(window=w, drop=True)
    De = mean_moving(ds, dm, threshold)
    Dm = De.mean.transpose("sigma_phi", "shields").values
    Ds = De.se.transpose("sigma_phi", "shields").values
    if ensemble:
        use = np.isfinite(Rs)  # cells with >= 2 moving seeds
        per, per_se = [], []
        for i in range(len(sig)):
            js = [j for j in from_002 if use[i, j]]
            per.append(float(np.mean(Rm[i, js])) if js else math.nan)
            per_se.append(float(math.sqrt(np.sum(Rs[i, js] ** 2)) / len(js)) if js else math.nan)
        trend = falls(per, per_se)
        js = [j for j in from_002 if use[i_hi, j] and Ds[i_hi, j] > 0]
        chi2, dof, p = homogeneity(Dm[i_hi, js], Ds[i_hi, js])
        spread = float(np.std(Dm[i_hi, js]) / np.mean(Dm[i_hi, js])) if js else math.nan
        agree = bool(trend["agree"] and dof >= 1 and p >= P_MIN)
        # the verdict: the fall over sigma_phi (>= Z_MIN SE), and d50,t at sigma_phi = 0.5 within +-MARGIN_D50 of
        # its mean over Theta, seed by seed: the same bed at every Theta, so the comparison is paired (each
        # seed's d50,t at a Theta over its own mean over the Theta values, two one-sided tests over the seeds)
        d_hi = dm.sel(sigma_phi=s_hi).transpose(SEED, "shields").values[:, from_002]
        mv_hi = moving.sel(sigma_phi=s_hi).transpose(SEED, "shields").values[:, from_002]
        full = np.all(mv_hi, axis=1) & np.all(np.isfinite(d_hi), axis=1)  # seeds that move at every Theta
        rel = d_hi[full] / d_hi[full].mean(axis=1, keepdims=True) - 1.0
        paired = []
        for c in range(rel.shape[1]) if rel.shape[0] >= 2 else ():
            m_, se_ = float(rel[:, c].mean()), float(rel[:, c].std(ddof=1) / math.sqrt(rel.shape[0]))
            paired.append(equivalence(m_, se_, rel.shape[0] - 1, MARGIN_D50) if se_ > 0 else
                          {"mean": m_, "low": m_, "high": m_, "se": 0.0,
                           "verdict": "holds" if abs(m_) < MARGIN_D50 else "fails"})
        eq2 = _combine(r["verdict"] for r in paired) if paired else "undecided"
        fall2 = "holds" if trend["agree"] else "fails" if (trend["z_fall"] <= -Z_MIN or trend["z_rise"] >= Z_MIN) \
            else "undecided"
        need2 = [seeds_to_decide_equivalence(r["mean"], r["se"] * math.sqrt(rel.shape[0]), MARGIN_D50)
                 for r in paired if r["verdict"] == "undecided"]
        widest2 = max((max(abs(r["low"]), abs(r["high"])) for r in paired), default=math.nan)
        out.append({
            "finding": "d50,t falls as sigma_phi grows and hardly depends on Theta",
            "verdict": _combine([fall2, eq2]),
            "test": f"the fall of d50,t/d50,b over sigma_phi >= {Z_MIN:g} SE with no rise of {Z_MIN:g} SE between "
                    f"neighbours; at sigma_phi = {s_hi:g}, paired over the {int(full.sum())} seeds that move at every "
                    f"Theta >= 0.02 (the same bed at each), two one-sided tests at 5 % each of each Theta's d50,t "
                    f"against the seed's own mean over Theta",
            "margin": f"+-{MARGIN_D50:.0%} over Theta; the widest 90 % interval reaches {widest2:.1%}",
            "seeds_to_decide": (None if any(n is None for n in need2) else max(need2)) if need2 else None,
            "measured": "d50,t/d50,b of the moving seeds (mean over Theta >= 0.02 of the cells with >= 2 moving "
                        "seeds), by sigma_phi: " + ", ".join(_pm(m, s) for m, s in zip(per, per_se))
                        + f"; largest rise between neighbours {_z(trend['z_rise'])}, fall from first to last "
                          f"{_z(trend['z_fall'])}; at sigma_phi = {s_hi:g} d50,t over Theta: chi2 = {chi2:.1f} for "
                          f"{dof} dof (p = {p:.2g}), a spread of {spread:.0%}",
            "agree": agree,
            "why": f"agree when d50,t/d50,b falls from the first to the last sigma_phi by >= {Z_MIN:g} SE with no "
                   f"rise of {Z_MIN:g} SE between neighbours, and d50,t at sigma_phi = {s_hi:g} is consistent with "
                   f"one value over Theta (chi-square p >= {P_MIN})",
            "statistic": f"fall {_z(trend['z_fall'])}, largest rise {_z(trend['z_rise'])}; chi-square over Theta "
                         f"p = {p:.2g}",
            "values": {"per_sigma": per, "per_sigma_se": per_se, **{k: trend[k] for k in ("z_rise", "z_fall")},
                       "chi2": chi2, "dof": dof, "p": p, "spread": spread}})
    else:
        per = [float(np.nanmean(Rm[i, from_002])) if np.isfinite(Rm[i, from_002]).any() else math.nan
               for i in range(len(sig))]
        finite = [v for v in per if math.isfinite(v)]
        monotone = all(b <= a + 0.02 for a, b in zip(finite, finite[1:]))
        d_hi = Dm[i_hi, from_002]
        spread = float(np.nanstd(d_hi) / np.nanmean(d_hi)) if np.isfinite(d_hi).any() else math.nan
        r_lo, r_hi = per[i_lo], per[i_hi]
        out.append({
            "finding": "d50,t falls as sigma_phi grows and hardly depends on Theta",
            "measured": f"d50,t/d50,b = {r_lo:.2f} at sigma_phi = {s_lo:g} and {r_hi:.2f} at {s_hi:g} "
                        f"(mean over Theta >= 0.02 where there is transport; by sigma_phi: "
                        + ", ".join(f"{v:.2f}" for v in per)
                        + f"); at sigma_phi = {s_hi:g} d50,t varies by {spread:.0%} over Theta",
            "agree": bool(r_hi < r_lo and monotone and spread < 0.15),
            "why": "one seed: agree when d50,t/d50,b falls with sigma_phi (within 0.02 per step, from the first "
                   "sigma_phi that transports) and varies by < 15 % over Theta",
            "statistic": f"steps within 0.02: {'yes' if monotone else 'no'}; spread over Theta {spread:.0%}",
            "values": {"per_sigma": per, "monotone": monotone, "spread": spread}})

    # 3. d50,t(z), per moving seed
    t04 = _nearest(th, 0.04)
    z = ds["z"].values
    cell = ds.sel(sigma_phi=s_hi, shields=t04)
    mov = moving.sel(sigma_phi=s_hi, shields=t04).values
    rows = []
    for k in range(cell.sizes[SEED]):
        if not mov[k]:
            continue
        c = cell.isel({SEED: k})
        zb = float(c["bed_surface_z"])
        prof = c["d50_transport_profile"].sel(window=w).values

        def at(h):
            return float(prof[int(np.argmin(np.abs(z - (zb + h))))])

        p0, p1, p3 = at(0.0), at(0.01), at(0.03)
        rows.append((p0, p1, p3, (p0 - p1) - abs(p1 - p3)))
    rows = np.array(rows, float).reshape(-1, 4)
    (m0, s0, _), (m1, s1, _), (m3, s3, _), (mx, sx, nx) = (mean_se(rows[:, c]) for c in range(4))
    head = f"sigma_phi = {s_hi:g}, Theta = {t04:g}"
    if nx == 0:
        out.append({"finding": "d50,t falls with height, fastest near the bed",
                    "measured": f"{head}: no seed transports", "agree": False,
                    "why": "agree when d50,t falls over the first cm above the bed by more than it changes, either "
                           "way, from 1 to 3 cm", "statistic": "no transport", "values": {"n": 0}})
    elif ensemble and nx >= 2:
        zx = zscore(mx, sx)
        out.append({
            "finding": "d50,t falls with height, fastest near the bed",
            "measured": f"{head}, {nx} moving seeds: d50,t = {_pm(m0, s0, '.0f', 1e6)} um at the bed surface, "
                        f"{_pm(m1, s1, '.0f', 1e6)} um 1 cm above, {_pm(m3, s3, '.0f', 1e6)} um 3 cm above; the drop "
                        f"over the first cm exceeds the change from 1 to 3 cm by {_pm(mx, sx, '.0f', 1e6)} um "
                        f"({_z(zx)})",
            "agree": bool(zx >= Z_MIN),
            "why": f"agree when, seed by seed, the drop of d50,t over the first cm above the bed exceeds its change "
                   f"(either way) from 1 to 3 cm, on average by >= {Z_MIN:g} SE",
            "statistic": f"excess of the near-bed drop {_z(zx)}",
            "values": {"d50_0": m0, "d50_1": m1, "d50_3": m3, "excess": mx, "excess_se": sx, "z": zx, "n": nx}})
    else:
        out.append({
            "finding": "d50,t falls with height, fastest near the bed",
            "measured": f"{head}: d50,t = {m0 * 1e6:.0f} um at the bed surface, {m1 * 1e6:.0f} um 1 cm above, "
                        f"{m3 * 1e6:.0f} um 3 cm above ({(m0 - m1) * 1e6:.0f} um over the first cm, "
                        f"{(m1 - m3) * 1e6 / 2:.0f} um/cm above)",
            "agree": bool(mx > 0),
            "why": "one moving seed: agree when d50,t falls over the first cm above the bed by more than it changes, "
                   "either way, from 1 to 3 cm",
            "statistic": f"excess of the near-bed drop {mx * 1e6:.0f} um",
            "values": {"d50_0": m0, "d50_1": m1, "d50_3": m3, "excess": mx, "n": nx}})

    # 4. q(z) shapes, per moving seed
    fold, fold_se, low, low_se = [], [], [], []
    layer_seeds = {layer: [] for layer in LAYERS}  # per layer, per sigma_phi: each moving seed's flux in it [m^2/s]
    qz_all = ds["flux_profile"].sel(window=w, shields=t04)
    Q = ds["total_flux"].sel(window=w, shields=t04)
    for s in sig:
        f_k, l_k = [], []
        per_layer = {layer: [] for layer in LAYERS}
        mv = moving.sel(sigma_phi=s, shields=t04).values
        for k in range(ds.sizes[SEED]):
            if not mv[k]:
                continue
            qz = qz_all.sel(sigma_phi=s).isel({SEED: k}).values
            zb = float(ds["bed_surface_z"].sel(sigma_phi=s, shields=t04).isel({SEED: k}))
            qtot = float(Q.sel(sigma_phi=s).isel({SEED: k}))
            f_k.append(efold_height(z - zb, qz))
            l_k.append(layer_integral(z, qz, zb, zb + 0.02) / qtot if qtot > 0 else math.nan)
            for lo_, hi_ in LAYERS:
                per_layer[(lo_, hi_)].append(layer_integral(z, qz, zb + lo_, zb + hi_))
        for layer in LAYERS:
            layer_seeds[layer].append(per_layer[layer])
        for vals, m_out, s_out in ((f_k, fold, fold_se), (l_k, low, low_se)):
            m, se, _ = mean_se(vals)
            m_out.append(m)
            s_out.append(se)
    sig_text = " (sigma_phi = " + ", ".join(f"{s:g}" for s in sig) + ")"
    if ensemble:
        chi2, dof, p = homogeneity(low, low_se)
        trend = falls(fold, fold_se)
        agree = bool(dof >= 1 and p >= P_MIN and trend["agree"])
        # the verdict: each layer's absolute flux equivalent over sigma_phi within +-MARGIN_LAYER (the share of Q
        # below 2 cm depends on the decay above by construction), and the decay height falling
        leq = {layer: group_equivalence(groups, MARGIN_LAYER) for layer, groups in layer_seeds.items()}
        decay = "holds" if trend["agree"] else "fails" if trend["z_fall"] <= -Z_MIN else "undecided"
        verdict4 = _combine([*(e["verdict"] for e in leq.values()), decay])
        need4 = [e["seeds"] for e in leq.values() if e["verdict"] == "undecided"]
        layer_text = "; ".join(
            f"{lo_ * 1e3:g}-{hi_ * 1e3:g} mm: {e['verdict']} (widest 90 % interval "
            + (f"{max(max(abs(r['low']), abs(r['high'])) for r in e['groups']):.0%})" if e["groups"] else "n/a)")
            for (lo_, hi_), e in leq.items())
        out.append({
            "finding": "q(z) is alike for all sigma_phi in the lowest ~2 cm, and decays faster above it for "
                       "larger sigma_phi",
            "measured": f"Theta = {t04:g}, moving seeds: share of Q in the lowest 2 cm "
                        + ", ".join(_pm(m, s) for m, s in zip(low, low_se))
                        + f" (chi2 = {chi2:.1f} for {dof} dof, p = {p:.2g}); e-folding height over 2-6 cm "
                        + ", ".join(_pm(m, s, '.1f', 1e3) for m, s in zip(fold, fold_se)) + " mm" + sig_text
                        + f"; largest rise between neighbours {_z(trend['z_rise'])}, fall from first to last "
                          f"{_z(trend['z_fall'])}",
            "agree": agree,
            "why": f"agree when the lowest-2-cm shares are consistent with one value (chi-square p >= {P_MIN}) and "
                   f"the e-folding height falls from the first to the last sigma_phi that transports by >= "
                   f"{Z_MIN:g} SE with no rise of {Z_MIN:g} SE between neighbours",
            "statistic": f"chi-square of the shares p = {p:.2g}; e-folding height fall {_z(trend['z_fall'])}, "
                         f"largest rise {_z(trend['z_rise'])}",
            "verdict": verdict4,
            "test": "two one-sided tests at 5 % each (90 % interval) of each sample's absolute flux in each layer "
                    "above the bed against the mean over the samples, the scatter of a seed pooled within the "
                    f"layer's cells: {layer_text}; the e-folding height falling by >= {Z_MIN:g} SE",
            "margin": f"+-{MARGIN_LAYER:.0%} per layer",
            "seeds_to_decide": (None if any(n is None for n in need4) else max(need4)) if need4 else None,
            "values": {"low": low, "low_se": low_se, "fold": fold, "fold_se": fold_se, "chi2": chi2, "dof": dof,
                       "p": p, **{k: trend[k] for k in ("z_rise", "z_fall")},
                       "layers": {f"{lo_ * 1e3:g}-{hi_ * 1e3:g} mm": e["verdict"] for (lo_, hi_), e in leq.items()}}})
    else:
        lo_arr, fo_arr = np.array(low), np.array(fold)
        finite = fo_arr[np.isfinite(fo_arr)]
        decreasing = finite.size > 1 and bool(np.all(np.diff(finite) <= 0.1 * finite.max()))
        width = float(np.nanmax(lo_arr) - np.nanmin(lo_arr)) if np.isfinite(lo_arr).any() else math.nan
        out.append({
            "finding": "q(z) is alike for all sigma_phi in the lowest ~2 cm, and decays faster above it for "
                       "larger sigma_phi",
            "measured": f"Theta = {t04:g}: share of Q in the lowest 2 cm " + ", ".join(f"{v:.2f}" for v in low)
                        + "; e-folding height over 2-6 cm " + ", ".join(f"{v * 1e3:.1f}" for v in fold) + " mm"
                        + sig_text,
            "agree": bool(width < 0.2 and decreasing and finite[-1] < finite[0]),
            "why": "one seed: agree when the lowest-2-cm shares differ by < 0.2 and the decay height falls from the "
                   "first to the last sigma_phi that transports (no rise of more than 10 % of its largest value "
                   "between neighbours)",
            "statistic": f"range of the shares {width:.2f}; decay height falls: "
                         f"{'yes' if decreasing and finite.size > 1 and finite[-1] < finite[0] else 'no'}",
            "values": {"low": low, "fold": fold, "width": width}})

    # 5. Theta = 0.01: onset fractions
    t01 = _nearest(th, 0.01)
    j01 = th.index(t01)
    n = on["seeds_complete"].transpose("sigma_phi", "shields").values[:, j01]
    k = on["seeds_transporting"].transpose("sigma_phi", "shields").values[:, j01]
    f01 = frac[:, j01]
    who = [f"{s:g}" for s, v in zip(sig, f01) if v > MAJORITY]
    tied = [f"{s:g}" for s, v in zip(sig, f01) if v == MAJORITY]
    agree = bool(f01[i_hi] > MAJORITY and all(v < MAJORITY for i, v in enumerate(f01) if i != i_hi))
    fractions = ", ".join(f"{int(a)}/{int(b)}" for a, b in zip(k, n))
    statistic = f"onset fractions {fractions}"
    # the verdict: each fraction against one half by its exact 95 % interval (Clopper-Pearson)
    sides = [fraction_verdict(a, b) if b > 0 else "undecided" for a, b in zip(k, n)]
    intervals = [binomial_interval(a, b) for a, b in zip(k, n)]
    others = [v for i, v in enumerate(sides) if i != i_hi]
    if sides[i_hi] == "below" or "above" in others:
        verdict5 = "fails"
    elif sides[i_hi] == "above" and all(v == "below" for v in others):
        verdict5 = "holds"
    else:
        verdict5 = "undecided"
    need5 = [seeds_to_decide_fraction(a, b) for a, b, v in zip(k, n, sides) if v == "undecided" and b > 0]
    interval_text = ", ".join(f"{int(a)}/{int(b)} [{lo_:.2f}, {hi_:.2f}]" for a, b, (lo_, hi_) in zip(k, n, intervals))
    if ensemble:
        qa = mean_all(ds, "total_flux", threshold).sel(window=w, shields=t01)
        measured = (f"seeds that transport at Theta = {t01:g}: {fractions}{sig_text}; in more than half of its "
                    f"seeds: sigma_phi = " + (", ".join(who) or "none")
                    + (f"; in half: sigma_phi = {', '.join(tied)}" if tied else "")
                    + "; steady Q, mean over all seeds ± SE: "
                    + ", ".join(_pm(m, e, ".2e") for m, e in zip(qa.mean.values, qa.se.values)) + " m^2/s")
    else:
        q1 = ds["total_flux"].sel(window=w, shields=t01).isel({SEED: 0}).values
        measured = (f"steady Q at Theta = {t01:g}: " + ", ".join(f"{v:.2e}" for v in q1) + f" m^2/s{sig_text}; "
                    f"transporting (Q* > {number(threshold)}): sigma_phi = " + (", ".join(who) or "none"))
    out.append({"finding": "at Theta = 0.01 only sigma_phi = 0.5 transports", "measured": measured, "agree": agree,
                "why": f"agree when sigma_phi = {s_hi:g} transports (steady Q* > {number(threshold)}) in more than "
                       f"half "
                       f"of its seeds and every other sigma_phi in less than half",
                "statistic": statistic, "verdict": verdict5,
                "test": f"exact (Clopper-Pearson) 95 % interval of each onset fraction against one half: "
                        f"{interval_text}{sig_text}; holds when sigma_phi = {s_hi:g} is above one half and every "
                        f"other below, fails when one says the opposite",
                "margin": "one half",
                "seeds_to_decide": (None if any(m is None for m in need5) else max(need5)) if need5 else None,
                "values": {"fraction": [float(v) for v in f01], "transporting": who,
                           "intervals": [list(iv) for iv in intervals], "sides": sides}})
    for f in out:  # the findings whose rule has no statistic of its own yet: the rule decides
        f.setdefault("verdict", "holds" if f["agree"] else "fails")
        f.setdefault("test", f["why"])
        f.setdefault("margin", "-")
        f.setdefault("seeds_to_decide", None)
    return out


def findings_table(source, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """The findings as a Markdown table (finding | measured | decided by | agree? | verdict): ``agree?`` is the rule
    of the point estimates (``why``), ``verdict`` the decision of the test it names (``test``, ``margin``), with
    the seeds that would decide an undecided one."""
    rows = ["| finding of the paper | this campaign | decided by | agree? | verdict (test, margin) |",
            "|---|---|---|---|---|"]
    for f in measure(source, threshold):
        need = f.get("seeds_to_decide")
        more = ""
        if f["verdict"] == "undecided":
            more = f"; about {need} seeds per cell would decide it" if need else "; no seed count up to 10,000 would"
        rows.append(f"| {f['finding']} | {f['measured']} | {f['statistic']} | "
                    f"{'agree' if f['agree'] else 'disagree'} ({f['why']}) | "
                    f"**{f['verdict']}** ({f['test']}; margin {f['margin']}{more}) |")
    return "\n".join(rows)
