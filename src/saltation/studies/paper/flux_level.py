"""Where the steady flux stands against the wind tunnel: Q*(Theta) of an ensemble beside Creyssels et al. (2009).

The paper's Fig. 4 compares the scaled steady flux Q* = Q / (d50 sqrt((s - 1) g d50)) with wind-tunnel
data and calls the agreement satisfactory. This module puts numbers on it, per Shields number, with the
ensemble's standard errors:

- the model: Q* of every run that transports (steady Q* > 1e-4, :mod:`.statistics`), pooled over the
  sigma_phi of the study and its seeds (the paper's finding 1: Q hardly depends on sigma_phi; a
  sigma_phi dependence shows up as a larger SE, so the pooling is conservative), mean ± 1 SE;
- the data: Creyssels et al. (2009), d = 242 um (package data ``data/reference/creyssels2009_flux.csv``),
  scaled with an assumed grain density (its value is not in the data; 2650 kg/m^3 by default, as
  :func:`.figures.fig4_flux`) and interpolated linearly in Theta to the model's Theta. Its stated
  uncertainty (5 % on u*, hence 10 % on Theta = rho_f u*^2 / ((rho_p - rho_f) g d), and 5 % on Q) enters
  as a standard error of the interpolated Q*: sqrt((0.05 Q*)^2 + (dQ*/dTheta 0.10 Theta)^2);
- the ratio model / data and the difference in units of the combined SE (z; none from a single run);
- a straight line Q* = a (Theta - Theta_t) fitted to each (weighted least squares, 1/SE^2), as the
  transport laws of the Bagnold-Owen type that the data follow near threshold: the slope ``a`` and the
  intercept Theta_t with their SEs. A difference in level then splits into one of slope (the flux per
  unit excess stress) and one of threshold (where transport starts); a Theta enters the model's fit with
  at least :data:`MIN_FIT_RUNS` runs that transport;
- the share of Q carried within :data:`NEAR_BED` = 1 mm of the initial bed surface (about 4 d50:
  rolling and reptating grains), per run, mean ± SE per Theta.

    >>> from saltation.studies.paper.flux_level import flux_level_table  # doctest: +SKIP
    >>> print(flux_level_table(["runs/paper", "runs/paper-onset"]))  # doctest: +SKIP
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from ...core.errors import SceneError
from .profiles import layer_integral
from .reference import REFERENCE_AIR_DENSITY, REFERENCE_GRAIN_DENSITY, REFERENCE_GRAVITY, reference_flux_data
from .statistics import SEED, TRANSPORT_THRESHOLD, complete, mean_se, steady_window, transports, with_seed
from .summaries import open_summaries

#: Thickness of the near-bed layer whose share of Q is reported [m].
NEAR_BED = 1e-3
#: A Theta enters the model's fit with at least this many runs that transport (an SE from fewer is itself too
#: uncertain to weight by).
MIN_FIT_RUNS = 3
#: The data's stated relative uncertainties on u* and on Q (Creyssels et al. 2009, the data file's header).
U_STAR_REL = 0.05
FLUX_REL = 0.05


def reference_scaled(rho_p: float = REFERENCE_GRAIN_DENSITY, rho_f: float = REFERENCE_AIR_DENSITY,
                     g: float = REFERENCE_GRAVITY) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The wind-tunnel data as (Theta, Q*, SE of Q* at fixed Theta), for grain density ``rho_p`` [kg/m^3].

    Theta = rho_f u*^2 / ((rho_p - rho_f) g d) (Eq. 16), Q* = (mass flux / rho_p) / (d sqrt((s - 1) g d)).
    """
    ref = reference_flux_data()
    d = ref["diameter"]
    theta = rho_f * ref["u_star"] ** 2 / ((rho_p - rho_f) * g * d)
    s = rho_p / rho_f
    q = ref["mass_flux"] / rho_p / (d * math.sqrt((s - 1.0) * g * d))
    slope = np.gradient(q, theta)
    se = np.hypot(FLUX_REL * q, slope * 2.0 * U_STAR_REL * theta)
    return theta, q, se


def fit_line(theta, q, se) -> dict:
    """Weighted least-squares Q* = a (Theta - Theta_t): ``slope`` a, ``threshold`` Theta_t and their SEs
    (from the covariance with the given SEs as absolute), and the reduced chi-square ``chi2_dof``. Points
    without a usable SE (not finite, or below 1e-9 of the value: seeds that all gave the same number) are left
    out, since their weight would be unbounded."""
    theta, q, se = (np.asarray(v, float) for v in (theta, q, se))
    ok = np.isfinite(theta) & np.isfinite(q) & np.isfinite(se) & (se > 1e-9 * np.abs(q))
    theta, q, se = theta[ok], q[ok], se[ok]
    if theta.size < 3:
        return {"slope": math.nan, "slope_se": math.nan, "threshold": math.nan, "threshold_se": math.nan,
                "chi2_dof": math.nan, "n": int(theta.size)}
    p0 = np.polyfit(theta, q, 1)
    (a, t0), cov = optimize.curve_fit(lambda x, a, t0: a * (x - t0), theta, q, p0=(p0[0], -p0[1] / p0[0]),
                                      sigma=se, absolute_sigma=True)
    chi2 = float(np.sum(((q - a * (theta - t0)) / se) ** 2))
    return {"slope": float(a), "slope_se": float(math.sqrt(cov[0, 0])), "threshold": float(t0),
            "threshold_se": float(math.sqrt(cov[1, 1])), "chi2_dof": chi2 / (theta.size - 2), "n": int(theta.size)}


def flux_level(source, threshold: float = TRANSPORT_THRESHOLD, rho_p_ref: float = REFERENCE_GRAIN_DENSITY,
               near_bed: float = NEAR_BED) -> dict:
    """The model's steady Q* per Theta (pooled moving runs) against the data, and the two straight-line fits.

    Returns ``{"rows": [...], "model_fit": {...}, "data_fit": {...}, "rho_p_ref": ...}``; each row has
    ``shields``, ``model`` / ``model_se`` / ``n`` (runs that transport) / ``runs`` (complete runs), ``data`` / ``data_se``
    (NaN outside the data's range of Theta), ``ratio``, ``z`` and ``near_bed_share`` / ``near_bed_share_se``.
    """
    ds = with_seed(open_summaries(source))
    w = steady_window(ds)
    moving = transports(ds, threshold)
    dims = [d for d in moving.dims if d != "shields"]
    other = [d for d in dims if d not in ("sigma_phi", SEED)]
    if "shields" not in moving.dims or other:
        raise SceneError("summary", ds.attrs.get("campaign", "?"),
                         "expected a study over shields (and sigma_phi, seed) only; "
                         + (f"this one also sweeps {', '.join(other)}: other physics are not pooled"
                            if other else "it has no dimension shields"))
    th_data, q_data, se_data = reference_scaled(rho_p_ref)
    z = ds["z"].values
    rows = []
    for t in (float(v) for v in ds["shields"].values):
        mov = moving.sel(shields=t).transpose(*dims).values.ravel()
        done = complete(ds).sel(shields=t).transpose(*dims).values.ravel()
        qs = ds["scaled_flux"].sel(shields=t, window=w).transpose(*dims).values.ravel()
        prof = ds["flux_profile"].sel(shields=t, window=w).transpose(*dims, "z").values.reshape(-1, z.size)
        zb = ds["bed_surface_z"].sel(shields=t).transpose(*dims).values.ravel()
        tot = ds["total_flux"].sel(shields=t, window=w).transpose(*dims).values.ravel()
        m, se, n = mean_se(qs[mov])
        shares = [layer_integral(z, prof[k], zb[k], zb[k] + near_bed) / tot[k] for k in np.flatnonzero(mov)]
        sh, sh_se, _ = mean_se(shares)
        inside = th_data[0] <= t <= th_data[-1]
        dq = float(np.interp(t, th_data, q_data)) if inside else math.nan
        dse = float(np.interp(t, th_data, se_data)) if inside else math.nan
        comb = math.hypot(se, dse) if math.isfinite(se) else dse
        rows.append({"shields": t, "model": m, "model_se": se, "n": n, "runs": int(done.sum()),
                     "data": dq, "data_se": dse, "ratio": m / dq if inside and n else math.nan,
                     "ratio_se": (m / dq) * math.hypot(se / m, dse / dq) if inside and n >= 2 else math.nan,
                     "z": (m - dq) / comb if inside and n >= 2 and comb > 0 else math.nan,
                     "near_bed_share": sh, "near_bed_share_se": sh_se})
    fit_rows = [r for r in rows if r["n"] >= MIN_FIT_RUNS]
    model_fit = fit_line([r["shields"] for r in fit_rows], [r["model"] for r in fit_rows],
                         [r["model_se"] for r in fit_rows])
    data_fit = fit_line(th_data, q_data, se_data)
    return {"rows": rows, "model_fit": model_fit, "data_fit": data_fit, "rho_p_ref": rho_p_ref,
            "window": w, "near_bed": near_bed}


def _pm(m, s, digits):
    if not math.isfinite(m):
        return "—"
    return f"{m:.{digits}f}" + (f" ± {s:.{digits}f}" if math.isfinite(s) else "")


def flux_level_table(source, threshold: float = TRANSPORT_THRESHOLD,
                     rho_p_ref: float = REFERENCE_GRAIN_DENSITY) -> str:
    """:func:`flux_level` as Markdown: the table per Theta and the two fits, with the slope and threshold
    differences in units of their combined SE."""
    res = flux_level(source, threshold, rho_p_ref)
    lines = [f"Steady Q* ({res['window']} window) of the runs that transport, pooled over sigma_phi and seeds, "
             f"against Creyssels et al. (2009) (d = 242 um, rho_p = {rho_p_ref:g} kg/m^3 assumed), mean ± 1 SE:", "",
             "| Theta | runs moving | Q* model | Q* data | model / data | z | share of Q within "
             f"{res['near_bed'] * 1e3:g} mm of the bed |", "|---|---|---|---|---|---|---|"]
    for r in res["rows"]:
        lines.append(f"| {r['shields']:g} | {r['n']}/{r['runs']} | {_pm(r['model'], r['model_se'], 4)} | "
                     f"{_pm(r['data'], r['data_se'], 4)} | {_pm(r['ratio'], r['ratio_se'], 2)} | "
                     + (f"{r['z']:+.1f}" if math.isfinite(r["z"]) else "—") + " | "
                     + (f"{_pm(r['near_bed_share'] * 100, r['near_bed_share_se'] * 100, 1)} %"
                        if math.isfinite(r["near_bed_share"]) else "—") + " |")
    mf, df = res["model_fit"], res["data_fit"]

    def zdiff(key):
        se = math.hypot(mf[key + "_se"], df[key + "_se"])
        return (mf[key] - df[key]) / se if se > 0 else math.nan

    lines += ["", "Straight-line fits Q* = a (Theta - Theta_t), weighted by 1/SE^2:", "",
              "| | a | Theta_t | reduced chi-square | points |", "|---|---|---|---|---|",
              f"| model | {_pm(mf['slope'], mf['slope_se'], 3)} | {_pm(mf['threshold'], mf['threshold_se'], 4)} | "
              f"{mf['chi2_dof']:.2f} | {mf['n']} |",
              f"| data | {_pm(df['slope'], df['slope_se'], 3)} | {_pm(df['threshold'], df['threshold_se'], 4)} | "
              f"{df['chi2_dof']:.2f} | {df['n']} |",
              f"| model - data | {mf['slope'] - df['slope']:+.3f} (z = {zdiff('slope'):+.1f}) | "
              f"{mf['threshold'] - df['threshold']:+.4f} (z = {zdiff('threshold'):+.1f}) | | |"]
    return "\n".join(lines)
