"""Figures 1-8 of Campmans & Wijnberg (2022) from a campaign summary (``summary.nc``) alone.

=====  =========================================================================================
Fig.   content (paper's caption, and what is drawn here)
=====  =========================================================================================
1      initial beds of the size distributions: the settled bed of each sigma_phi, grains to scale,
       and the bed's cumulative size distribution by volume
2      snapshot of grains in transport (paper: Theta = 0.05, sigma_phi = 0.5): the last snapshot,
       grains to scale coloured by diameter, a tail behind each grain along its velocity
3      (a) the wind u(z, t) adapting to the grains, (b) Q(t) (paper: sigma_phi = 0.5, Theta = 0.04);
       (b) also shows the other sigma_phi at that Theta
4      scaled steady flux Q* = Q / (d50 sqrt((s - 1) g d50)) against Theta, with the wind-tunnel data
       of Creyssels et al. (2009) (package data ``data/reference/creyssels2009_flux.csv``)
5      size distribution of the bed (black), of the steady flux (colour) and of the flux if every
       grain moved at one speed (grey), one panel per sigma_phi, at ``theta_ref``
6      d50,t against sigma_phi for every Theta, steady (solid) and transient (dashed)
7      steady d50,t against height, one line per sigma_phi, at ``theta_ref``
8      vertical flux profiles q(z) per sigma_phi, one panel per Theta: (a) steady, (b) transient
=====  =========================================================================================

The paper does not say which Theta Figs. 5 and 7 show; ``theta_ref`` (default
0.04, the paper scene's) is drawn in full, the other Theta faintly. Where the
summary lacks the exact value asked for (a miniature campaign) the nearest
one is used, and the figure's title says which. Each sigma_phi has one colour
in every figure (:func:`sigma_colour`).

With several seeds (a summary with a dimension ``seed``, or several summaries
combined along it: :func:`~saltation.studies.paper.statistics.combine`) the figures
draw the statistics of :mod:`.statistics`: error bars and bands are 1 standard
error over the seeds; Fig. 4 (a) is the mean over all seeds (a seed without
transport counts as zero), Figs. 4 (b) and 5-8 the mean over the seeds that
transport; open markers in Figs. 4 and 6 are cells where not every seed
transports, labelled with their onset fraction k/n; Fig. 3 (b) is the mean
Q(t) of the seeds. The grain pictures (Figs. 1, 2) and u(z, t) (Fig. 3 a) show
one member, the first complete seed of the cell, and say which. With one
seed there are no error bars. Any other swept dimension: its first value.

The Creyssels et al. data give u_* and a mass flux for d = 242 um sand; to
put them on the axes of Fig. 4 the grain density of the experiment is needed,
which the data file does not give: ``REFERENCE_GRAIN_DENSITY`` = 2650 kg/m^3
(quartz, the mineral of natural sand) and the air density of Table 1,
1.225 kg/m^3, are used; both are parameters of :func:`make_figures`.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import xarray as xr

from .reference import REFERENCE_AIR_DENSITY, REFERENCE_GRAIN_DENSITY, REFERENCE_GRAVITY, reference_flux_data
from .statistics import SEED, TRANSPORT_THRESHOLD, complete, mean_all, mean_moving, number, onset, with_seed
from .summaries import open_summaries

#: sigma_phi colours: blue (well sorted, sigma_phi = 0) to red (poorly sorted, 0.5), as the paper's Fig. 8.
SIGMA_COLOURS = ["#1f4bb4", "#2b9fd8", "#3aa655", "#d4b01f", "#ef7a1a", "#d62728"]
SIGMA_RANGE = (0.0, 0.5)


def sigma_colour(sigma: float, lo: float = SIGMA_RANGE[0], hi: float = SIGMA_RANGE[1]):
    """The colour of ``sigma`` (blue at ``lo`` to red at ``hi``), the same in every figure."""
    from matplotlib.colors import LinearSegmentedColormap

    cmap = LinearSegmentedColormap.from_list("sigma_phi", SIGMA_COLOURS)
    x = 0.0 if hi <= lo else (float(sigma) - lo) / (hi - lo)
    return cmap(min(max(x, 0.0), 1.0))


class _Ensemble:
    """The summary with sweep dimensions ``sigma_phi``, ``shields`` and ``seed`` (scalar ones expanded), its
    ensemble statistics, and one member per cell for the pictures (the first complete seed)."""

    def __init__(self, ds: xr.Dataset, threshold: float = TRANSPORT_THRESHOLD):
        for name in ("sigma_phi", "shields"):
            if name not in ds.coords:
                from ...core.errors import SceneError

                raise SceneError("summary", ds.attrs.get("campaign", "?"),
                                 f"expected a campaign over {name} (the paper's figures need sigma_phi and Theta)")
            if name not in ds.dims:
                ds = ds.expand_dims(name)
        ds = with_seed(ds)
        other = [d for d in ds["run_complete"].dims if d not in ("sigma_phi", "shields", SEED)]
        if other:
            ds = ds.isel({d: 0 for d in other})
        if "run_digest" in ds:
            ds = ds.drop_vars("run_digest")
        self.raw = ds.transpose("sigma_phi", "shields", SEED, ...)
        self.threshold = threshold
        self.onset = onset(self.raw, threshold)
        self.n_seeds = int(self.onset["seeds_complete"].max())
        self.min_seeds = int(self.onset["seeds_complete"].where(self.onset["seeds_complete"] > 0).min())
        first = complete(self.raw).argmax(SEED)  # the first complete seed of each cell (0 where none)
        self.grains = self.raw.isel({SEED: first})
        self.ds = self.grains
        self.done = self.onset["seeds_complete"] > 0
        self.sigmas = [float(s) for s in ds["sigma_phi"].values]
        self.thetas = [float(t) for t in ds["shields"].values]
        lo, hi = min(self.sigmas + [SIGMA_RANGE[0]]), max(self.sigmas + [SIGMA_RANGE[1]])
        self.colour = lambda s: sigma_colour(s, lo, hi)
        self.z = ds["z"].values
        self._cache = {}

    def nearest_done(self, sigma=None, theta=None):
        """(sigma, theta) of a complete member nearest to the asked values."""
        best, key = None, None
        for s in self.sigmas:
            for t in self.thetas:
                if not bool(self.done.sel(sigma_phi=s, shields=t)):
                    continue
                k = (abs(s - sigma) if sigma is not None else 0.0) + (abs(t - theta) * 10 if theta is not None else 0)
                if key is None or k < key:
                    best, key = (s, t), k
        return best

    def done_at(self, s, t) -> bool:
        return bool(self.done.sel(sigma_phi=s, shields=t))

    def moves_at(self, s, t) -> bool:
        return int(self.onset["seeds_transporting"].sel(sigma_phi=s, shields=t)) > 0

    def fraction(self, s, t) -> tuple[int, int]:
        """(k, n): seeds that transport, complete seeds."""
        return (int(self.onset["seeds_transporting"].sel(sigma_phi=s, shields=t)),
                int(self.onset["seeds_complete"].sel(sigma_phi=s, shields=t)))

    def seed_label(self, s, t) -> str:
        """``", seed 2"`` for the member drawn at (s, t) when the study has several seeds, else ``""``."""
        if self.n_seeds < 2 or SEED not in self.grains.coords:
            return ""
        return f", seed {self.grains[SEED].sel(sigma_phi=s, shields=t).item()}"

    def seeds_note(self) -> str:
        seeds = (f"{self.n_seeds}" if self.min_seeds == self.n_seeds else f"{self.min_seeds}-{self.n_seeds}")
        return f"; mean of {seeds} seeds per cell, error bars 1 SE" if self.n_seeds > 1 else ""

    def at(self, s, t, grains=False):
        return self.grains.sel(sigma_phi=s, shields=t)

    def all_seeds(self, name):
        """Mean over all complete seeds (no transport = 0 in the steady window) of a variable, with its SE."""
        key = ("all", name)
        if key not in self._cache:
            self._cache[key] = mean_all(self.raw, name, self.threshold)
        return self._cache[key]

    def moving(self, name):
        """Mean over the seeds that transport of a variable, with its SE."""
        key = ("moving", name)
        if key not in self._cache:
            self._cache[key] = mean_moving(self.raw, name, self.threshold)
        return self._cache[key]

    def sigma_legend(self, ax, **kw):
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color=self.colour(s), lw=2, label=f"$\\sigma_\\phi$ = {s:g}") for s in self.sigmas]
        ax.legend(handles=handles, fontsize="small", **kw)


def _values(e, **sel):
    """(mean, se) of an Estimate at ``sel`` as float arrays."""
    return np.asarray(e.mean.sel(**sel).values, float), np.asarray(e.se.sel(**sel).values, float)


def _partial_markers(ax, st, x, y, cells, colour, size=6):
    """Open markers, labelled k/n when k > 0, at the points (x, y) whose cells (sigma, theta) have seeds that
    do not transport."""
    for xi, yi, (s, t) in zip(x, y, cells):
        k, n = st.fraction(s, t)
        if n > 0 and k < n and np.isfinite(yi):
            ax.plot([xi], [yi], "o", ms=size + 1, mfc="white", mec=colour, mew=1.4, zorder=4)
            if k > 0:
                ax.annotate(f"{k}/{n}", (xi, yi), textcoords="offset points", xytext=(4, 4), fontsize="x-small",
                            color=colour)


def _figure(width, height):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _window(ds, name):
    names = [str(w) for w in ds["window"].values]
    return name if name in names else names[0]


def _grains(ax, x, z, d, colours, edge="none"):
    from matplotlib.collections import EllipseCollection

    ok = np.isfinite(x) & np.isfinite(z) & np.isfinite(d)
    coll = EllipseCollection(d[ok], d[ok], np.zeros(ok.sum()), units="xy", offsets=np.column_stack([x[ok], z[ok]]),
                             offset_transform=ax.transData, facecolors=np.asarray(colours)[ok] if np.ndim(colours) > 1
                             else colours, edgecolors=edge, linewidths=0.2)
    ax.add_collection(coll)
    return coll


def _diameter_axis(ax, axis="x"):
    """Log axis of diameters in um, labelled at round values."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    set_scale = ax.set_xscale if axis == "x" else ax.set_yscale
    set_scale("log")
    a = ax.xaxis if axis == "x" else ax.yaxis
    a.set_major_locator(FixedLocator([20, 50, 100, 200, 300, 500, 1000, 2000]))
    a.set_major_formatter(ScalarFormatter())
    a.set_minor_formatter(NullFormatter())


def fig1_beds(st: _Ensemble):
    """Fig. 1: the settled bed of each sigma_phi, and the bed size distributions."""
    n = len(st.sigmas)
    lx = float(np.nanmax(st.ds["domain_length"].values))
    height = float(np.nanmax(st.grains["bed_z"].values + st.grains["grain_diameter"].values / 2)) + 0.2e-3
    row = min(2.2, max(0.9, 7.0 * height / lx + 0.45))  # the beds to scale in a 7 inch wide column
    fig = _figure(11, row * n + 0.8)
    gs = fig.add_gridspec(n, 2, width_ratios=[2.2, 1])
    dist = fig.add_subplot(gs[:, 1])
    for i, s in enumerate(st.sigmas):
        t = next((t for t in st.thetas if st.done_at(s, t)), None)
        ax = fig.add_subplot(gs[i, 0])
        if t is None:
            ax.text(0.5, 0.5, f"sigma_phi = {s:g}: no complete run", ha="center", transform=ax.transAxes)
            ax.set_axis_off()
            continue
        g = st.at(s, t, grains=True)
        d = g["grain_diameter"].values
        fixed = g["grain_fixed"].values > 0
        x, z = g["bed_x"].values, g["bed_z"].values
        cols = np.array([st.colour(s) if not f else (0.45, 0.45, 0.45, 1.0) for f in fixed])
        _grains(ax, x * 1e3, z * 1e3, d * 1e3, cols)
        ax.set_xlim(0, float(g["domain_length"]) * 1e3)
        ax.set_ylim(-0.2, height * 1e3)  # one scale for all beds
        ax.set_aspect("equal")
        ax.set_ylabel("z [mm]")
        ax.set_title(f"$\\sigma_\\phi$ = {s:g}{st.seed_label(s, t)}", fontsize="small", loc="left")
        if i == n - 1:
            ax.set_xlabel("x [mm]")
        mobile = ~fixed
        dm = np.sort(d[mobile])
        vol = dm**3
        cum = np.cumsum(vol) / vol.sum()
        dist.plot(dm * 1e6, 100 * cum, color=st.colour(s), lw=2, label=f"$\\sigma_\\phi$ = {s:g}")
    d50 = float(np.nanmean(st.ds["d50_nominal"].values))
    dist.axvline(d50 * 1e6, color="k", ls=":", lw=1)
    dist.axhline(50, color="k", ls=":", lw=1)
    _diameter_axis(dist)
    dist.set_xlabel("grain diameter d [µm]")
    dist.set_ylabel("bed volume finer than d [%]")
    dist.set_title("bed size distributions (by volume)", fontsize="small")
    dist.legend(fontsize="small")
    fig.suptitle(f"Fig. 1. Initial (settled) beds, each with d50,b = {d50 * 1e6:.0f} µm")
    return fig


def fig2_snapshot(st: _Ensemble, sigma=0.5, theta=0.05, tail_time=2e-3, max_height=0.5):
    """Fig. 2: the last snapshot of one run (paper: Theta = 0.05, sigma_phi = 0.5).

    The picture is to scale and shows heights up to ``max_height`` times the domain length;
    the title counts the grains above it.
    """
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.colors import LogNorm

    s, t = st.nearest_done(sigma, theta)
    g = st.at(s, t, grains=True)
    d = g["grain_diameter"].values
    x, z = g["snapshot_x"].values, g["snapshot_z"].values
    vx, vz = g["snapshot_vx"].values, g["snapshot_vz"].values
    fixed = g["grain_fixed"].values > 0
    mob = ~fixed & np.isfinite(d)
    Lx = float(g["domain_length"])
    top = float(np.nanmax((z + d / 2)[mob])) if mob.any() else 5e-3
    top = max(min(top * 1.05, max_height * Lx), 3e-3)
    above = int(np.sum(mob & (z - d / 2 > top)))
    width = 11.0
    fig = _figure(width, min(12.0, max(3.0, width * top / Lx * 0.9 + 1.2)))
    ax = fig.add_subplot()
    norm = LogNorm(vmin=float(np.nanmin(d[mob])) * 0.99e6, vmax=float(np.nanmax(d[mob])) * 1.01e6) \
        if mob.any() else None
    cmap = colormaps["viridis"]
    cols = np.array([(0.45, 0.45, 0.45, 1.0) if f else cmap(norm(di * 1e6)) for f, di in zip(fixed, d)])
    segs = [((xi * 1e3, zi * 1e3), ((xi - vxi * tail_time) * 1e3, (zi - vzi * tail_time) * 1e3))
            for xi, zi, vxi, vzi, m in zip(x, z, vx, vz, mob) if m]
    ax.add_collection(LineCollection(segs, colors="0.35", linewidths=0.6, zorder=1))
    coll = _grains(ax, x * 1e3, z * 1e3, d * 1e3, cols)
    coll.set_zorder(2)
    ax.set_xlim(0, Lx * 1e3)
    ax.set_ylim(-0.3, top * 1e3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    if norm is not None:
        from matplotlib.cm import ScalarMappable

        fig.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="grain diameter [µm]", shrink=0.8)
    ts = float(g["snapshot_time"])
    fig.suptitle(f"Fig. 2. Snapshot at t = {ts:.3g} s, $\\Theta$ = {t:g}, $\\sigma_\\phi$ = {s:g}"
                 f"{st.seed_label(s, t)}; "
                 f"tails: the distance moved in {tail_time * 1e3:g} ms"
                 + (f"\n({above} grains above z = {top * 1e3:.3g} mm not shown)" if above else ""))
    return fig


def fig3_wind_and_flux(st: _Ensemble, sigma=0.5, theta=0.04):
    """Fig. 3: (a) u(z, t), (b) Q(t) (paper: sigma_phi = 0.5, Theta = 0.04)."""
    from matplotlib.ticker import MaxNLocator

    s, t = st.nearest_done(sigma, theta)
    r = st.at(s, t)
    fig = _figure(11, 4.2)
    a, b = fig.subplots(1, 2)
    tw = r["wind_record_time"].values
    ok = np.isfinite(tw)
    u = r["wind_speed"].values[ok]
    z = st.z
    zpos = z > 0
    if ok.sum() >= 2:
        edges_t = np.concatenate([[tw[ok][0]], 0.5 * (tw[ok][1:] + tw[ok][:-1]), [tw[ok][-1]]])
        zc = z[zpos]
        edges_z = np.concatenate([[zc[0] * 0.75], np.sqrt(zc[1:] * zc[:-1]), [zc[-1]]])
        mesh = a.pcolormesh(edges_t, edges_z, u[:, zpos].T, shading="flat", cmap="viridis")
        fig.colorbar(mesh, ax=a, label="wind speed u [m/s]")
    else:
        a.plot(u[0, zpos], z[zpos], color="k")
    a.set_yscale("log")
    a.set_xlabel("time t [s]")
    a.set_ylabel("height z [m]")
    a.set_title(f"(a) u(z, t), $\\sigma_\\phi$ = {s:g}, $\\Theta$ = {t:g}{st.seed_label(s, t)}", fontsize="small")
    series = st.all_seeds("flux_series")
    for si in st.sigmas:
        if not st.done_at(si, t):
            continue
        ri = st.at(si, t)
        tt = ri["record_time"].values
        rho = _rho_p(ri)
        q, se = _values(series, sigma_phi=si, shields=t)
        main = si == s
        b.plot(tt, q * rho * 1e3, color=st.colour(si), lw=2.2 if main else 1.0, alpha=1.0 if main else 0.7)
        if main and np.isfinite(se).any():
            b.fill_between(tt, (q - se) * rho * 1e3, (q + se) * rho * 1e3, color=st.colour(si), alpha=0.25, lw=0)
    steady = float(r["window_start"].sel(window=_window(st.ds, "steady")))
    b.axvline(steady, color="k", ls="--", lw=1)
    b.set_xlabel("time t [s]")
    for ax in (a, b):
        ax.xaxis.set_major_locator(MaxNLocator(6))
    b.set_ylabel("mass flux $\\rho_p$ Q(t) [g m$^{-1}$ s$^{-1}$]")
    b.set_title(f"(b) vertically integrated flux, $\\Theta$ = {t:g} (dashed: start of the steady window)"
                + (f"\nmean of the seeds; band: 1 SE of $\\sigma_\\phi$ = {s:g}" if st.n_seeds > 1 else ""),
                fontsize="small")
    st.sigma_legend(b, loc="upper left")
    fig.suptitle("Fig. 3. Coupled wind boundary layer and sediment transport")
    return fig


def _rho_p(r) -> float:
    q, m = r["total_flux"].values, r["mass_flux"].values
    ok = np.isfinite(q) & (q != 0)
    return float(np.median(m[ok] / q[ok])) if ok.any() else 2650.0


def fig4_flux(st: _Ensemble, rho_p_ref=REFERENCE_GRAIN_DENSITY, rho_f_ref=REFERENCE_AIR_DENSITY):
    """Fig. 4: scaled steady flux Q* against Theta, (a) mean over all seeds (no transport = 0), (b) mean over the
    seeds that transport, with the wind-tunnel data of Creyssels et al. (2009); error bars 1 SE."""
    fig = _figure(12, 5)
    pa, pb = fig.subplots(1, 2, sharey=True)
    w = _window(st.ds, "steady")
    cells = {s: [(s, t) for t in st.thetas] for s in st.sigmas}
    for ax, e in ((pa, st.all_seeds("scaled_flux")), (pb, st.moving("scaled_flux"))):
        for s in st.sigmas:
            q, se = _values(e, sigma_phi=s, window=w)
            ax.errorbar(st.thetas, q, yerr=se, fmt="o-", color=st.colour(s), capsize=2, ms=5,
                        label=f"$\\sigma_\\phi$ = {s:g}")
            _partial_markers(ax, st, st.thetas, q, cells[s], st.colour(s))
    ref = reference_flux_data()
    d = ref["diameter"]
    g = REFERENCE_GRAVITY
    theta = rho_f_ref * ref["u_star"] ** 2 / ((rho_p_ref - rho_f_ref) * g * d)
    sref = rho_p_ref / rho_f_ref
    qstar = ref["mass_flux"] / rho_p_ref / (d * math.sqrt((sref - 1) * g * d))
    pb.plot(theta, qstar, "ks", mfc="none", label=f"Creyssels et al. (2009), d = 242 µm\n"
                                                 f"($\\rho_p$ = {rho_p_ref:g} kg m$^{{-3}}$ assumed)")
    several = st.n_seeds > 1
    pa.set_title("(a) mean over all seeds, a seed without transport as 0" if several else
                 "(a) every member, 0 without transport", fontsize="small")
    pb.set_title("(b) mean over the seeds that transport" if several else "(b) the members that transport",
                 fontsize="small")
    for ax in (pa, pb):
        ax.set_xlabel("Shields number $\\Theta$")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
    pa.set_ylabel("scaled steady flux $Q^* = Q / (d_{50}\\sqrt{(s-1) g d_{50}})$")
    pa.legend(fontsize="small")
    pb.legend(fontsize="small")
    fig.suptitle(f"Fig. 4. Scaled steady transport ({w} window) against the Shields number{st.seeds_note()}\n"
                 f"open markers: not every seed transports (Q* > {number(st.threshold)}), labelled k/n")
    return fig


def _density_per_phi(frac, st):
    width = float(st.ds.attrs.get("diameter_bin_width_phi", 0.05))
    return frac / width


def fig5_size_distributions(st: _Ensemble, theta_ref=0.04):
    """Fig. 5: size distribution of the bed and of the steady flux, one panel per sigma_phi."""
    n = len(st.sigmas)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig = _figure(4 * cols, 3.2 * rows + 0.6)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    d = st.ds["diameter"].values * 1e6
    w = _window(st.ds, "steady")
    t_ref = min(st.thetas, key=lambda t: abs(t - theta_ref))
    bed_v, bed_a = st.all_seeds("bed_volume_fraction"), st.all_seeds("bed_area_fraction")
    flux = st.moving("transport_fraction")
    for ax, s in zip(axes, st.sigmas):
        done = [t for t in st.thetas if st.done_at(s, t)]
        if not done:
            ax.set_axis_off()
            continue
        ax.plot(d, _density_per_phi(_values(bed_v, sigma_phi=s, shields=done[0])[0], st), color="k", lw=1.8,
                label="bed", drawstyle="steps-mid")
        ax.plot(d, _density_per_phi(_values(bed_a, sigma_phi=s, shields=done[0])[0], st), color="0.6", lw=1.5,
                label="bed at one speed", drawstyle="steps-mid")
        for t in done:
            if not st.moves_at(s, t):
                continue
            f, se = (_density_per_phi(v, st) for v in _values(flux, sigma_phi=s, shields=t, window=w))
            main = t == t_ref
            k, nn = st.fraction(s, t)
            ax.plot(d, f, color=st.colour(s), lw=2 if main else 0.8, alpha=1 if main else 0.35,
                    label=(f"flux, $\\Theta$ = {t:g}" + (f" ({k}/{nn} seeds)" if st.n_seeds > 1 else ""))
                    if main else None, drawstyle="steps-mid")
            if main and np.isfinite(se).any():
                ax.fill_between(d, f - se, f + se, step="mid", color=st.colour(s), alpha=0.25, lw=0)
        _diameter_axis(ax)
        ax.set_title(f"$\\sigma_\\phi$ = {s:g}", fontsize="small")
        ax.set_xlabel("grain diameter d [µm]")
        ax.set_ylabel("fraction per unit phi [1/phi]")
        ax.legend(fontsize="x-small")
    for ax in axes[n:]:
        ax.set_axis_off()
    fig.suptitle(f"Fig. 5. Size distribution of the bed (black) and of the {w} flux\n(colour: "
                 f"$\\Theta$ = {t_ref:g}; faint: other $\\Theta$; grey: every grain at one speed)"
                 + ("\nflux: mean of the seeds that transport, band 1 SE; bed: mean of the seeds"
                    if st.n_seeds > 1 else ""))
    return fig


def fig6_d50_vs_sigma(st: _Ensemble):
    """Fig. 6: d50,t against sigma_phi, steady (solid) and transient (dashed), one line per Theta: the mean over
    the seeds that transport, error bars 1 SE; open markers where not every seed transports (k/n)."""
    from matplotlib import colormaps

    fig = _figure(7.5, 5)
    ax = fig.add_subplot()
    cmap = colormaps["Greys"]
    windows = [str(w) for w in st.ds["window"].values]
    d50 = st.moving("d50_transport")
    for i, t in enumerate(st.thetas):
        shade = cmap(0.35 + 0.65 * (i + 1) / len(st.thetas))
        for w, ls in (("steady", "-"), ("transient", "--")):
            if w not in windows:
                continue
            y, se = (v * 1e6 for v in _values(d50, shields=t, window=w))
            ax.errorbar(st.sigmas, y, yerr=se, fmt=ls, color=shade, lw=1.4, capsize=2,
                        label=f"$\\Theta$ = {t:g}" if w == "steady" else None)
            ax.scatter(st.sigmas, y, c=[st.colour(s) for s in st.sigmas], s=30 if w == "steady" else 18,
                       zorder=3, edgecolors="k", linewidths=0.4)
            if w == "steady":
                for s, yi in zip(st.sigmas, y):
                    _partial_markers(ax, st, [s], [yi], [(s, t)], st.colour(s), size=5)
    d50b = float(np.nanmean(st.ds["d50_nominal"].values))
    ax.axhline(d50b * 1e6, color="k", ls=":", lw=1, label="d50,b")
    ax.set_xlabel("standard deviation of the bed $\\sigma_\\phi$ [phi]")
    ax.set_ylabel("median diameter in transport $d_{50,t}$ [µm]")
    ax.legend(fontsize="small", ncol=2)
    fig.suptitle("Fig. 6. d50,t against $\\sigma_\\phi$: steady (solid) and transient (dashed)\n"
                 "markers coloured by $\\sigma_\\phi$" + ("\nmean of the seeds that transport, error bars 1 SE; "
                                                           "open: k/n seeds transport" if st.n_seeds > 1 else ""))
    return fig


def _profile_mask(q, fraction=1e-3):
    q = np.asarray(q, float)
    top = np.nanmax(q) if np.isfinite(q).any() else np.nan
    return np.isfinite(q) & (q > fraction * top) if np.isfinite(top) and top > 0 else np.zeros(q.shape, bool)


def fig7_d50_vs_height(st: _Ensemble, theta_ref=0.04):
    """Fig. 7: steady d50,t against height, one line per sigma_phi (heights where q > 1e-3 max q): the mean over
    the seeds that transport, band 1 SE at ``theta_ref``."""
    fig = _figure(7, 5.5)
    ax = fig.add_subplot()
    w = _window(st.ds, "steady")
    t_ref = min(st.thetas, key=lambda t: abs(t - theta_ref))
    zmax = 0.0
    qz, dz = st.moving("flux_profile"), st.moving("d50_transport_profile")
    for s in st.sigmas:
        for t in st.thetas:
            if not st.moves_at(s, t):
                continue
            q = _values(qz, sigma_phi=s, shields=t, window=w)[0]
            y, se = _values(dz, sigma_phi=s, shields=t, window=w)
            ok = _profile_mask(q) & np.isfinite(y)
            if not ok.any():
                continue
            main = t == t_ref
            ax.plot(y[ok] * 1e6, st.z[ok] * 1e3, color=st.colour(s), lw=2 if main else 0.7, alpha=1 if main else 0.3,
                    label=f"$\\sigma_\\phi$ = {s:g}" if main else None)
            if main and np.isfinite(se[ok]).any():
                ax.fill_betweenx(st.z[ok] * 1e3, (y[ok] - se[ok]) * 1e6, (y[ok] + se[ok]) * 1e6, color=st.colour(s),
                                 alpha=0.25, lw=0)
            zmax = max(zmax, float(st.z[ok].max()))
    ax.set_xlabel("median diameter in transport $d_{50,t}(z)$ [µm]")
    ax.set_ylabel("height z [mm]")
    if zmax > 0:
        ax.set_ylim(0, zmax * 1e3 * 1.02)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize="small")
    fig.suptitle(f"Fig. 7. Vertical structure of d50,t, {w} ($\\Theta$ = {t_ref:g}; faint: other $\\Theta$)"
                 + ("\nmean of the seeds that transport, band 1 SE" if st.n_seeds > 1 else ""))
    return fig


def fig8_flux_profiles(st: _Ensemble):
    """Fig. 8: q(z) per sigma_phi, one panel per Theta; (a) steady, (b) transient: the mean over the seeds that
    transport, band 1 SE."""
    windows = [w for w in ("steady", "transient") if w in [str(x) for x in st.ds["window"].values]]
    n = len(st.thetas)
    fig = _figure(min(2.3 * n + 1, 18), 3.4 * len(windows) + 0.6)
    axes = fig.subplots(len(windows), n, sharey=True, squeeze=False)
    zmax = 0.0
    qz = st.moving("flux_profile")
    for row, w in enumerate(windows):
        for col, t in enumerate(st.thetas):
            ax = axes[row, col]
            for s in st.sigmas:
                if not st.moves_at(s, t):
                    continue
                q, se = _values(qz, sigma_phi=s, shields=t, window=w)
                ok = _profile_mask(q, 1e-4)
                if ok.any():
                    ax.plot(q[ok], st.z[ok] * 1e3, color=st.colour(s), lw=1.4)
                    if np.isfinite(se[ok]).any():
                        ax.fill_betweenx(st.z[ok] * 1e3, q[ok] - se[ok], q[ok] + se[ok], color=st.colour(s),
                                         alpha=0.2, lw=0)
                    zmax = max(zmax, float(st.z[ok].max()))
            if not any(st.moves_at(s, t) for s in st.sigmas):
                ax.text(0.5, 0.5, "no transport", ha="center", va="center", transform=ax.transAxes,
                        fontsize="small", color="0.4")
            ax.set_xscale("log")
            ax.set_title(f"({'ab'[row]}) {w}, $\\Theta$ = {t:g}", fontsize="small")
            ax.set_xlabel("q(z) [m/s]")
            if col == 0:
                ax.set_ylabel("height z [mm]")
    if zmax > 0:
        axes[0, 0].set_ylim(0, zmax * 1e3 * 1.02)
    st.sigma_legend(axes[0, -1], loc="upper right")
    fig.suptitle("Fig. 8. Vertical flux profiles q(z)\n(a) steady, (b) the whole run including the transient"
                 + ("\nmean of the seeds that transport, band 1 SE" if st.n_seeds > 1 else ""))
    return fig


FIGURES = {
    1: ("fig1_beds", fig1_beds),
    2: ("fig2_snapshot", fig2_snapshot),
    3: ("fig3_wind_flux", fig3_wind_and_flux),
    4: ("fig4_flux_vs_shields", fig4_flux),
    5: ("fig5_size_distributions", fig5_size_distributions),
    6: ("fig6_d50_vs_sigma", fig6_d50_vs_sigma),
    7: ("fig7_d50_vs_height", fig7_d50_vs_height),
    8: ("fig8_flux_profiles", fig8_flux_profiles),
}


def make_figures(source, outdir, formats=("png", "pdf"), figures=None, theta_ref=0.04,
                 rho_p_ref=REFERENCE_GRAIN_DENSITY, rho_f_ref=REFERENCE_AIR_DENSITY, dpi=150,
                 threshold=TRANSPORT_THRESHOLD) -> list[Path]:
    """Write Figures 1-8 (or those numbered in ``figures``) as ``outdir/figN_<name>.<format>``.

    ``source`` is a campaign folder (its ``summary.nc``, built first if it is
    missing), a summary file, or a list of them: summaries of one study with
    different seeds, combined along ``seed`` (:func:`.statistics.combine`).
    ``threshold``: the steady Q* above which a member transports. Returns the
    paths written.
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        from ...core.errors import SceneError

        raise SceneError("figures", str(source), "need matplotlib: install saltation[plot]") from None
    sources = [source] if isinstance(source, (str, Path, xr.Dataset)) else list(source)
    for src in sources:
        if not isinstance(src, xr.Dataset) and Path(src).is_dir() and not (Path(src) / "summary.nc").is_file():
            from ...campaign.summary import write_summary
            from .summary_hooks import PaperSummary

            write_summary(src, study=PaperSummary())
    st = _Ensemble(open_summaries(sources), threshold)
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    written = []
    for num in sorted(figures or FIGURES):
        name, fn = FIGURES[num]
        kwargs = {}
        if num in (5, 7):
            kwargs["theta_ref"] = theta_ref
        if num == 4:
            kwargs.update(rho_p_ref=rho_p_ref, rho_f_ref=rho_f_ref)
        fig = fn(st, **kwargs)
        for fmt in formats:
            p = outdir / f"{name}.{fmt}"
            fig.savefig(p, dpi=dpi)
            written.append(p)
    return written
