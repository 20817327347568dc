"""Transport observables from the in-loop accumulators (Eq. 14–15).

``Qg[w, i]`` holds ``sum_n (V_i/d_i) u_x,i^n dt / Lx`` over the samples of
window ``w``; ``Qz[w, i, j]`` the same quantity resolved on the slabs of the
flow grid (per unit height). Dividing by the window length ``T`` gives
Eq. 14 and the vertical flux profile q(z).
"""

from __future__ import annotations

import numpy as np

from ..kernels.layout import D
from .observers import Observer
from .variables import Output


def d50_transport(d, q) -> float:
    """Eq. 15: sort grains by diameter; the first diameter at which the cumulative flux reaches half the total.

    Returns NaN when the total flux is not positive (no transport).
    """
    q = np.asarray(q, dtype=float)
    return float(d50_transport_columns(d, q.reshape(-1, 1))[0])


def uniform_speed_d50(d) -> float:
    """Eq. 15 if every grain moved at one speed u: Eq. 14 gives Q_i = V_i u / (d_i Lx) ∝ d_i^2 (V_i = pi d_i^3 / 6),
    so the flux-weighted median of the diameters with weights d_i^2 [m]. It is what the V/d weighting alone does to
    d50,t, below the bed's volume median (weights d_i^3): the sorting is what d50,t adds beyond it (issue of the
    results: 0.885 d50,b for sigma_phi = 0.5).

    >>> uniform_speed_d50([1.0, 2.0, 3.0])   # weights 1, 4, 9: the running sum first reaches 7 at d = 3
    3.0
    >>> uniform_speed_d50([1.0, 1.0, 1.0, 2.0])   # weights 1, 1, 1, 4: half of 7 is reached at d = 2
    2.0
    """
    d = np.asarray(d, dtype=float)
    return d50_transport(d, d * d)


def flux_outputs(Qg, Qz, d, wtime):
    """The output variables of Eq. 14–15 for every window (see docs/output.md).

    ``wtime[w]`` is the sampled length T of window w (the sum of the sample
    weights, so a window that does not fall on whole samples is still
    normalised exactly); an empty window gives NaN.
    """
    T = np.asarray(wtime, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(T > 0, 1.0 / np.where(T > 0, T, 1.0), np.nan)
    grain_flux = Qg * inv[:, None]
    profile_g = Qz * inv[:, None, None]  # (w, grain, z)
    flux_profile = profile_g.sum(axis=1)
    total = grain_flux.sum(axis=1)
    d50 = d50_transport_columns(d, grain_flux.T)  # Eq. 15 of each window's grain fluxes
    d50z = np.full((len(T), Qz.shape[2]), np.nan)
    for w in range(len(T)):
        if T[w] > 0:  # a window not sampled (yet) is NaN throughout, as Eq. 15 of NaN fluxes is
            d50z[w] = d50_transport_columns(d, profile_g[w])
    return {"grain_flux": grain_flux, "total_flux": total, "flux_profile": flux_profile,
            "d50_transport": d50, "d50_transport_profile": d50z, "window_length": T}


def d50_transport_columns(d, q) -> np.ndarray:
    """Eq. 15 at every height: :func:`d50_transport` of ``d`` and each column ``q[:, j]`` (q: grain x z), NaN where
    a column is all zero or its total is not positive.

    The same numbers bit for bit as that function column by column (``tests/test_fluxes.py`` checks it): the totals
    are the same pairwise sums (each column summed as one contiguous row), the running sums the same sequential ones
    (a cumulative sum down the sorted grains adds each column in the same order), the crossing the same rule. Done
    for all heights at once, it costs a few array passes instead of an argsort and a dozen small calls per height
    (a run of 22 windows, 1,500 grains and 1,001 heights writes it at every checkpoint:
    ``benchmarks/checkpoint_cost.py``).

    >>> d50_transport_columns([1.0, 2.0, 3.0], [[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])   # the middle grain; no flux
    array([ 2., nan])
    """
    d = np.asarray(d, dtype=float)
    q = np.asarray(q, dtype=float)
    out = np.full(q.shape[1], np.nan)
    live = np.flatnonzero(np.any(q != 0, axis=0))
    if live.size == 0 or d.size == 0:
        return out
    qt = q.T[live]  # (height, grain), C-ordered: each height's fluxes one contiguous row
    total = qt.sum(axis=1)  # a row's pairwise sum, as a column's own
    keep = total > 0  # the others are NaN
    live, qt, total = live[keep], qt[keep], total[keep]
    if live.size == 0:
        return out
    order = np.argsort(d, kind="stable")
    c = np.cumsum(qt[:, order], axis=1)  # each row added in the sorted order, one grain after the other
    # the first crossing: with grains moving upwind (q < 0) the running sum is not monotone, so no bisection
    half = 0.5 * total
    k = np.where(c[:, -1] >= half, np.argmax(c >= half[:, None], axis=1), d.size - 1)
    out[live] = d[order][k]
    return out


class FluxAverages(Observer):
    """The window averages of the in-loop accumulators (Eq. 14-15), written at the end of every run.

    It has no trigger: the compiled step accumulates (``kernels.loops.accumulate``), this
    observer turns the accumulators into the outputs below (per grain, fixed grains zero).
    """

    name = "fluxes"
    reads = ("Qg", "Qz", "wtime", "windows", "G")
    outputs = (
        Output("grain_flux", ("window", "grain"), "m^2/s", "time-averaged volume flux per unit width of each grain "
                                                           "(Eq. 14)"),
        Output("total_flux", ("window",), "m^2/s", "time-averaged total volume flux per unit width Q = sum_i Q_i"),
        Output("flux_profile", ("window", "z"), "m/s", "time-averaged vertical profile of the volume flux q(z); "
                                                       "integral over z is Q"),
        Output("d50_transport", ("window",), "m", "median diameter of the transported grains, weighted by flux "
                                                  "(Eq. 15)"),
        Output("d50_transport_profile", ("window", "z"), "m", "median diameter of the flux at each height (Eq. 15 "
                                                              "on q(z))"),
        Output("window_start", ("window",), "s", "start of the averaging window"),
        Output("window_end", ("window",), "s", "end of the averaging window (clipped to the run)"),
        Output("window_length", ("window",), "s", "sampled length T of the averaging window (Eq. 14)"),
    )

    def fire(self, sim):  # pragma: no cover - no trigger
        pass

    def variables(self, sim):


        nm, n = sim.mobile_count, sim.grain_count  # every grain of the run (those removed at an outflow too)
        fl = flux_outputs(sim.Qg, sim.Qz, sim.user_rows([D])[0, :nm], sim.wtime)  # Qg, Qz: the user's order
        grain_flux = np.zeros(fl["grain_flux"].shape[:-1] + (n,))
        grain_flux[..., :nm] = fl["grain_flux"]
        return {"grain_flux": grain_flux, "total_flux": fl["total_flux"], "flux_profile": fl["flux_profile"],
                "d50_transport": fl["d50_transport"], "d50_transport_profile": fl["d50_transport_profile"],
                "window_start": sim.windows[:, 0].copy(), "window_end": np.minimum(sim.windows[:, 1], sim.time),
                "window_length": fl["window_length"]}
