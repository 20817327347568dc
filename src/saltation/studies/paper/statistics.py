"""Statistics over the seeds of a campaign: who transports, means with standard errors, summaries combined.

A campaign with ``seeds = [1, 2, 3]`` repeats every member on another bed sample (the same size
distribution, other grains in other places), and ``summary.nc`` gains a dimension ``seed``. The
figures, the findings and the tables are drawn from the statistics below, computed for every
*cell* of the other dimensions (one (sigma_phi, Theta) of the paper's study):

transports
    a member transports when its steady scaled flux Q* = Q / (d50,b sqrt((s - 1) g d50,b))
    (``scaled_flux``, steady window) exceeds :data:`TRANSPORT_THRESHOLD` = 1e-4. In the paper
    scene (rho_p = 2700 kg/m^3, d50,b = 250 um) that is Q = 5.8e-8 m^2/s, 0.16 g/m/s: about a
    twentieth of the flux of one 250 um grain kept moving at 1 m/s over the 2.5 cm domain. The
    members of the single-seed paper campaign lie far on either side: at most Q* = 2e-8 (a few
    grains creeping or hopping once) or at least 5e-3 (docs/reproduction.md).
onset fraction
    of a cell: the fraction k / n of its n complete seeds that transport.
mean over all seeds
    the mean over the cell's complete seeds, a seed that does not transport counted as zero in
    the steady window (its transient values, and series such as Q(t), count as they are). For
    the quantities that vanish without transport: Q, rho_p Q, Q*, q(z), Q(t).
mean over the moving seeds
    the mean over the seeds that transport (by their steady flux; all windows of such a seed).
    For any quantity: d50,t, d50,t(z), q(z), the fluxes.
standard error (SE)
    s / sqrt(n), s the sample standard deviation (ddof = 1) of the n values averaged (per
    element: a height where some seeds have no value averages the others); NaN for n < 2.

A summary without a dimension ``seed`` has one seed per cell: onset fractions 0 or 1, means
equal to the values, no standard errors (and so no error bars). :func:`combine` joins summaries
of one study made with different seeds (``paper`` and ``paper-onset``) along ``seed``. These are
the variables the paper's study adds to every summary (its hook
:meth:`~saltation.studies.paper.study.PaperStudy.summary_statistics`).

>>> import numpy as np, xarray as xr
>>> ds = xr.Dataset({"scaled_flux": (("seed", "window"), [[0.02, 0.01], [0.04, 0.03], [0.5, 1e-6]]),
...                  "total_flux": (("seed", "window"), [[1.0, 2.0], [3.0, 4.0], [5.0, 1e-9]]),
...                  "run_complete": (("seed",), [1, 1, 1])},
...                 coords={"seed": [1, 2, 3], "window": ["transient", "steady"]})
>>> int(onset(ds)["seeds_transporting"]), float(onset(ds)["onset_fraction"])
(2, 0.6666666666666666)
>>> e = mean_all(ds, "total_flux").sel(window="steady")   # (2 + 4 + 0) / 3, its SE
>>> float(e.mean), round(float(e.se), 6)
(2.0, 1.154701)
>>> m = mean_moving(ds, "total_flux").sel(window="steady")  # (2 + 4) / 2, SE = sqrt(2) / sqrt(2)
>>> float(m.mean), float(m.se), int(m.n)
(3.0, 1.0, 2)
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import xarray as xr

from ...campaign.combine import combine as combine_summaries
from ...campaign.spec import SEED

#: A member transports when its steady scaled flux Q* exceeds this (see the module docstring).
TRANSPORT_THRESHOLD = 1e-4


def number(x: float) -> str:
    """``x`` short: 1e-4, 0.05, 2."""
    text = f"{x:.0e}" if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e4) else f"{x:g}"
    return text.replace("e-0", "e-").replace("e+0", "e")


#: Quantities that vanish without transport: their mean over all seeds counts a still seed as zero.
FLUXES = ("total_flux", "mass_flux", "scaled_flux")
#: Quantities whose mean over the moving seeds summary.nc holds.
MOVING = ("total_flux", "mass_flux", "scaled_flux", "d50_transport")

#: The variables of summary.nc made here (:func:`statistics`): name -> (units, long_name).
VARIABLES = {
    "transports": ("1", f"1 where the member transports: steady scaled flux Q* > {number(TRANSPORT_THRESHOLD)}; "
                        "0 where "
                        "it does not; NaN where its output is missing"),
    "seeds_complete": ("1", "number of seeds with a complete output"),
    "seeds_transporting": ("1", "number of seeds that transport (steady Q* above the threshold)"),
    "onset_fraction": ("1", "fraction of the complete seeds that transport (NaN without a complete seed)"),
}
_UNITS = {"total_flux": "m^2/s", "mass_flux": "kg/m/s", "scaled_flux": "1", "d50_transport": "m"}
for _v in FLUXES:
    VARIABLES[f"{_v}_seed_mean"] = (_UNITS[_v], f"{_v}: mean over the complete seeds, a seed without transport "
                                                "counted as zero in the steady window")
    VARIABLES[f"{_v}_seed_se"] = (_UNITS[_v], f"standard error of {_v}_seed_mean: std (ddof = 1) / sqrt(n); NaN "
                                              "for n < 2")
for _v in MOVING:
    VARIABLES[f"{_v}_moving_mean"] = (_UNITS[_v], f"{_v}: mean over the seeds that transport")
    VARIABLES[f"{_v}_moving_se"] = (_UNITS[_v], f"standard error of {_v}_moving_mean: std (ddof = 1) / sqrt(n); "
                                                "NaN for n < 2")
del _v


def steady_window(ds) -> str:
    """The window that decides transport: ``steady``, else the last window of the summary."""
    names = [str(w) for w in ds["window"].values]
    return "steady" if "steady" in names else names[-1]


def with_seed(obj):
    """``obj`` (Dataset or DataArray) with a dimension ``seed``: as it is, or of length 1 (from the scalar
    coordinate ``seed`` when it has one)."""
    if SEED in obj.dims:
        return obj
    return obj.expand_dims(SEED)


def complete(ds) -> xr.DataArray:
    """True for the members with a complete output (``run_complete``), along the member dimensions and ``seed``."""
    return with_seed(ds)["run_complete"].fillna(0) > 0


def transports(ds, threshold: float = TRANSPORT_THRESHOLD) -> xr.DataArray:
    """True for the complete members whose steady scaled flux exceeds ``threshold``."""
    ds = with_seed(ds)
    q = ds["scaled_flux"].sel(window=steady_window(ds), drop=True)
    return (q > threshold) & complete(ds)


@dataclass(frozen=True)
class Estimate:
    """A mean over seeds: ``mean``, its standard error ``se`` (NaN for ``n`` < 2) and ``n``, the seeds averaged."""

    mean: xr.DataArray
    se: xr.DataArray
    n: xr.DataArray

    def sel(self, **kw) -> Estimate:
        return Estimate(self.mean.sel(**kw), self.se.sel(**kw), self.n.sel(**kw))


def estimate(values: xr.DataArray) -> Estimate:
    """Mean, standard error (std with ddof = 1 over sqrt(n)) and count over ``seed`` of ``values``, NaN left out."""
    values = with_seed(values)
    n = values.count(SEED)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN cells and n = 1: NaN, as intended
        mean = values.mean(SEED, skipna=True)
        sd = values.std(SEED, ddof=1, skipna=True)
    return Estimate(mean.where(n > 0), (sd / np.sqrt(n.where(n > 0))).where(n >= 2), n)


def mean_se(values) -> tuple[float, float, int]:
    """The same for a plain sequence of numbers: (mean, SE, n), NaN left out; SE NaN for n < 2."""
    x = np.asarray(values, float)
    x = x[np.isfinite(x)]
    n = int(x.size)
    if n == 0:
        return math.nan, math.nan, 0
    return float(x.mean()), float(x.std(ddof=1) / math.sqrt(n)) if n >= 2 else math.nan, n


def _values(ds, var):
    return with_seed(ds[var] if isinstance(var, str) else var)


def mean_all(ds, var, threshold: float = TRANSPORT_THRESHOLD) -> Estimate:
    """Mean over the complete seeds of ``var`` (a name or a DataArray of the summary), a seed without transport
    counted as zero in the steady window."""
    ds = with_seed(ds)
    v = _values(ds, var)
    still = ~transports(ds, threshold)
    if "window" in v.dims:
        still = still & (v["window"] == steady_window(ds))
        v = v.where(~still, 0.0)
    return estimate(v.where(complete(ds)))


def mean_moving(ds, var, threshold: float = TRANSPORT_THRESHOLD) -> Estimate:
    """Mean over the seeds that transport of ``var`` (a name or a DataArray of the summary)."""
    ds = with_seed(ds)
    return estimate(_values(ds, var).where(transports(ds, threshold)))


def onset(ds, threshold: float = TRANSPORT_THRESHOLD) -> xr.Dataset:
    """``seeds_complete`` n, ``seeds_transporting`` k and ``onset_fraction`` k / n of every cell."""
    ds = with_seed(ds)
    n = complete(ds).sum(SEED)
    k = transports(ds, threshold).sum(SEED)
    return xr.Dataset({"seeds_complete": n, "seeds_transporting": k, "onset_fraction": (k / n).where(n > 0)})


def statistics(ds, threshold: float = TRANSPORT_THRESHOLD) -> xr.Dataset:
    """The ensemble variables of summary.nc (:data:`VARIABLES`), each with ``units`` and ``long_name``."""
    had_seed = SEED in ds.dims
    ds = with_seed(ds)
    moving = transports(ds, threshold).astype(float).where(complete(ds))
    out = {"transports": moving if had_seed else moving.isel({SEED: 0}, drop=True)}
    on = onset(ds, threshold)
    out.update({name: on[name].astype(float) for name in on})
    for v in FLUXES:
        e = mean_all(ds, v, threshold)
        out[f"{v}_seed_mean"], out[f"{v}_seed_se"] = e.mean, e.se
    for v in MOVING:
        e = mean_moving(ds, v, threshold)
        out[f"{v}_moving_mean"], out[f"{v}_moving_se"] = e.mean, e.se
    res = xr.Dataset(out)
    if SEED in res.coords and SEED not in res.dims:
        res = res.drop_vars(SEED)
    for name in res.data_vars:
        units, long_name = VARIABLES[name]
        res[name].attrs.update({"units": units, "long_name": long_name})
    return res


def add_statistics(ds, threshold: float = TRANSPORT_THRESHOLD) -> xr.Dataset:
    """``ds`` with its ensemble variables (re)computed."""
    ds = ds.drop_vars([v for v in VARIABLES if v in ds.variables])
    return ds.assign(statistics(ds, threshold).data_vars)


# ---- several summaries of one study -> one summary along seed ----

def combine(datasets) -> xr.Dataset:
    """Summaries of one study with different seeds (e.g. ``paper`` and ``paper-onset``) as one summary along
    ``seed`` (:func:`saltation.campaign.combine.combine`: the union of their cells and seeds, NaN with
    ``run_complete = 0`` where none of them has the member), the ensemble variables recomputed."""
    return add_statistics(combine_summaries(list(datasets), drop=VARIABLES))
