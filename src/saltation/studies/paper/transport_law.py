"""The ensemble's steady flux as the transport law AeoLiS takes: the Bagnold form per fraction, fitted.

AeoLiS 3.0.1 (``method_transport = "bagnold"``, ``transport.py: equilibrium``; ``threshold.py:
compute_grainsize``) gives each sediment fraction i the equilibrium mass flux

    q_i = w_i C_b (rho_a / g) (u* - u*th,i)^3,     u*th,i = A_a sqrt((rho_g - rho_a) / rho_a g d_i)

(its equilibrium concentration C_b rho_a / g (u* - u*th,i)^3 / u times the grain speed u), with w_i the weight of
the fraction, which at saturation is its share of the bed by mass whatever the bed interaction parameter
``bi``. The total is Q = sum_i q_i [kg/m/s]. There is no hiding term: a fraction's flux depends on its own
diameter only.

The fit (:func:`fit_bagnold`): the two constants ``Cb`` and ``Aa`` by weighted least squares
(``scipy.optimize.curve_fit``, absolute sigma) of the model's total against the ensemble's steady mass flux rho_p Q
per Shields number (the mean over the seeds that transport, weighted by its SE), u* from Theta by Eq. 16 and the
bed's d50, the fractions w_i the bed's composition by volume (``bed_volume_fraction``: one density), per sample
sigma_phi. Reported: Cb and Aa with their SEs (none for a constant at its bound 0: an SE there is no interval),
the reduced chi-square, the model's Q(Theta) against the DEM's, and the fractional rates: the fitted form's
q_i / (w_i Q) against its own bed weights (:func:`bagnold_rates`), the DEM's q_i / (f_i Q) against its
uniform-speed shares (:mod:`.fractional`), each model against its own reference. ``bi`` is not fitted here: it matters only away from saturation, in the supply-limited runs.

    >>> round(bagnold_flux(0.4, [250e-6], [1.0], cb=1.5, aa=0.085), 6)   # one fraction, AeoLiS's defaults
    0.001554
"""

from __future__ import annotations

import math

import numpy as np
from scipy import optimize

from ...core.errors import SceneError
from .fractional import cell_rates, crossover, largest_moving
from .statistics import SEED, TRANSPORT_THRESHOLD, mean_se, steady_window, transports, with_seed
from .summaries import open_summaries

#: AeoLiS 3.0.1's defaults (``constants.py``): Cb, Aa, and the air and grain densities the fit uses.
AEOLIS_CB = 1.5
AEOLIS_AA = 0.085
G = 9.81


def bagnold_flux(u_star, d, w, cb: float, aa: float, rho_a: float = 1.225, rho_g: float = 2700.0,
                 g: float = G) -> float:
    """The total equilibrium mass flux [kg/m/s] of fractions of diameters ``d`` [m] and weights ``w`` (summing to
    1) at shear velocity ``u_star`` [m/s] (see the module docstring); a fraction below its threshold carries 0."""
    d, w = np.asarray(d, float), np.asarray(w, float)
    uth = aa * np.sqrt((rho_g - rho_a) / rho_a * g * d)
    return float(np.sum(w * cb * rho_a / g * np.clip(u_star - uth, 0.0, None) ** 3))


def bagnold_rates(u_star, d, w, aa: float, rho_a: float = 1.225, rho_g: float = 2700.0, g: float = G):
    """The fractional rate q_i / (w_i Q) of the Bagnold form against its own bed weights ``w``: 1 for every class
    at Aa = 0 (no size dependence at all), falling with d_i above 0. The DEM's rate (:mod:`.fractional`) is taken
    against its own uniform-speed shares; each model against its own reference. Cb cancels."""
    d, w = np.asarray(d, float), np.asarray(w, float)
    uth = aa * np.sqrt((rho_g - rho_a) / rho_a * g * d)
    q = w * np.clip(u_star - uth, 0.0, None) ** 3
    return (q / q.sum()) / w


def fit_bagnold(source, threshold: float = TRANSPORT_THRESHOLD, rho_p: float = 2700.0, rho_a: float = 1.225) -> dict:
    """Per sample sigma_phi: ``{"cb", "cb_se", "aa", "aa_se", "chi2_dof", "rows": [(Theta, u*, DEM mean, SE, n,
    fitted)], "crossover_dem", "largest_dem", and the fit's rates "fine_rate_fit", "coarse_rate_fit"}`` (see the module docstring)."""
    ds = with_seed(open_summaries(source))
    for name in ("bed_volume_fraction", "mass_flux"):
        if name not in ds:
            raise SceneError("summary", ds.attrs.get("campaign", "?"), f"expected {name}")
    w_name = steady_window(ds)
    moving = transports(ds, threshold)
    diam = ds["diameter"].values
    out = {}
    for s in (float(v) for v in ds["sigma_phi"].values):
        rows = []
        for t in (float(v) for v in ds["shields"].values):
            mov = moving.sel(sigma_phi=s, shields=t).transpose(SEED).values.astype(bool)
            vals = ds["mass_flux"].sel(sigma_phi=s, shields=t, window=w_name).transpose(SEED).values[mov]
            m, se, n = mean_se(vals)
            if n >= 2 and se > 0:
                d50 = float(np.nanmean(ds["d50_bed"].sel(sigma_phi=s, shields=t).values))
                u = math.sqrt(t * (rho_p - rho_a) * G * d50 / rho_a)
                rows.append([t, u, m, se, n])
        if len(rows) < 3:
            continue
        vf = ds["bed_volume_fraction"].sel(sigma_phi=s).mean([k for k in ("shields", SEED)
                                                              if k in ds["bed_volume_fraction"].dims]).values
        keep = np.isfinite(vf) & (vf > 0)
        d, w = diam[keep], vf[keep] / vf[keep].sum()
        u = np.array([r[1] for r in rows])
        q = np.array([r[2] for r in rows])
        se = np.array([r[3] for r in rows])

        def model(uu, cb, aa):
            return np.array([bagnold_flux(x, d, w, cb, aa, rho_a, rho_p) for x in uu])

        (cb, aa), cov = optimize.curve_fit(model, u, q, p0=(AEOLIS_CB, AEOLIS_AA), sigma=se, absolute_sigma=True,
                                           bounds=([0.0, 0.0], [np.inf, 1.0]))
        fitted = model(u, cb, aa)
        chi2 = float(np.sum(((q - fitted) / se) ** 2)) / max(len(rows) - 2, 1)
        res = {"cb": float(cb), "cb_se": float(math.sqrt(cov[0, 0])), "aa": float(aa),
               "aa_se": float(math.sqrt(cov[1, 1])), "chi2_dof": chi2,
               "rows": [(*r, float(f)) for r, f in zip(rows, fitted)]}
        # the fractional rate at Theta = 0.04 (or the middle Theta fitted): the DEM's against the fitted form's
        t_ref = 0.04 if any(math.isclose(r[0], 0.04) for r in rows) else rows[len(rows) // 2][0]
        res["theta_rates"] = t_ref
        x, r = cell_rates(ds, s, t_ref, w_name, moving)  # a fitted Theta has moving seeds; classes: fractional.py
        r_dem = np.nanmean(r, axis=0)
        d50 = float(np.nanmean(ds["d50_bed"].sel(sigma_phi=s, shields=t_ref).values))
        u_ref = math.sqrt(t_ref * (rho_p - rho_a) * G * d50 / rho_a)
        r_fit = bagnold_rates(u_ref, diam[keep], w, aa, rho_a, rho_p)
        r_fit_ok = np.interp(x, diam[keep] / d50, np.nan_to_num(r_fit))
        res["crossover_dem"] = crossover(x, r_dem)
        res["largest_dem"] = largest_moving(x, r_dem)
        res["coarse_rate_fit"] = float(np.interp(1.0, x, r_fit_ok))
        res["fine_rate_fit"] = float(r_fit_ok[0])
        res["fine_rate_dem"] = float(r_dem[0])
        res["aa_at_bound"] = bool(aa < 1e-6)
        out[s] = res
    return out


def transport_law_table(source, threshold: float = TRANSPORT_THRESHOLD) -> str:
    """:func:`fit_bagnold` as Markdown."""
    res = fit_bagnold(source, threshold)
    lines = ["AeoLiS's Bagnold form per fraction, q_i = w_i Cb (rho_a/g) (u* - Aa sqrt((rho_p - rho_a)/rho_a g d_i))^3 "
             "(w_i the bed's volume fractions), fitted to the steady rho_p Q of the runs that transport (mean ± SE "
             f"per Theta, weighted by it; AeoLiS's defaults Cb = {AEOLIS_CB:g}, Aa = {AEOLIS_AA:g}):", "",
             "| sigma_phi | Cb | Aa | reduced chi-square | Q fitted / DEM per Theta | q_i/(f_i Q) = 1 at d/d50,b, "
             "the DEM | the fit's q_i/(w_i Q) at the finest class and at d50,b (the DEM's q_i/(f_i Q)) |",
             "|---|---|---|---|---|---|---|"]
    for s, r in sorted(res.items()):
        per = ", ".join(f"{row[0]:g}: {row[5] / row[2]:.2f}" for row in r["rows"])
        cd = f"{r['crossover_dem']:.2f}" if math.isfinite(r["crossover_dem"]) else "none"
        aa = "0 (at the bound: no SE)" if r["aa_at_bound"] else f"{r['aa']:.3f} ± {r['aa_se']:.3f}"
        lines.append(f"| {s:g} | {r['cb']:.2f} ± {r['cb_se']:.2f} | {aa} | "
                     f"{r['chi2_dof']:.1f} | {per} | {cd} "
                     f"(Theta {r['theta_rates']:g}) | {r['fine_rate_fit']:.2f}, {r['coarse_rate_fit']:.2f} (DEM "
                     f"{r['fine_rate_dem']:.1f}, 0 above {r['largest_dem']:.2f} d50,b) |")
    return "\n".join(lines)
