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
in every figure (:func:`sigma_colour`). A summary with several seeds is
averaged over them (the grain pictures show the first seed).

The Creyssels et al. data give u_* and a mass flux for d = 242 um sand; to
put them on the axes of Fig. 4 the grain density of the experiment is needed,
which the data file does not give: ``REFERENCE_GRAIN_DENSITY`` = 2650 kg/m^3
(quartz, the mineral of natural sand) and the air density of Table 1,
1.225 kg/m^3, are used; both are parameters of :func:`make_figures`.
"""

from __future__ import annotations

import csv
import io
import math
from importlib import resources
from pathlib import Path

import numpy as np
import xarray as xr

#: Grain and air density used to scale the Creyssels et al. (2009) data (see the module docstring).
REFERENCE_GRAIN_DENSITY = 2650.0
REFERENCE_AIR_DENSITY = 1.225
REFERENCE_GRAVITY = 9.81
#: sigma_phi colours: blue (well sorted, sigma_phi = 0) to red (poorly sorted, 0.5), as the paper's Fig. 8.
SIGMA_COLOURS = ["#1f4bb4", "#2b9fd8", "#3aa655", "#d4b01f", "#ef7a1a", "#d62728"]
SIGMA_RANGE = (0.0, 0.5)


def sigma_colour(sigma: float, lo: float = SIGMA_RANGE[0], hi: float = SIGMA_RANGE[1]):
    """The colour of ``sigma`` (blue at ``lo`` to red at ``hi``), the same in every figure."""
    from matplotlib.colors import LinearSegmentedColormap

    cmap = LinearSegmentedColormap.from_list("sigma_phi", SIGMA_COLOURS)
    x = 0.0 if hi <= lo else (float(sigma) - lo) / (hi - lo)
    return cmap(min(max(x, 0.0), 1.0))


def reference_flux_data() -> dict:
    """The Creyssels et al. (2009) data: ``{"u_star": m/s, "mass_flux": kg/m/s, "diameter": m, "header": str}``."""
    text = (resources.files("saltation") / "data" / "reference" / "creyssels2009_flux.csv").read_text()
    header = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    rows = [r for r in csv.reader(io.StringIO("\n".join(line for line in text.splitlines()
                                                            if not line.startswith("#")))) if r]
    u = np.array([float(r[0]) for r in rows[1:]])
    q = np.array([float(r[1]) for r in rows[1:]]) * 1e-3  # g/m/s -> kg/m/s
    return {"u_star": u, "mass_flux": q, "diameter": 242e-6, "header": header}


class _Study:
    """The summary with sweep dimensions ``sigma_phi`` and ``shields`` (scalar ones expanded)."""

    def __init__(self, ds: xr.Dataset):
        for name in ("sigma_phi", "shields"):
            if name not in ds.coords:
                from ..core.errors import SceneError

                raise SceneError("summary", ds.attrs.get("campaign", "?"),
                                 f"expected a campaign over {name} (the paper's figures need sigma_phi and Theta)")
            if name not in ds.dims:
                ds = ds.expand_dims(name)
        extra = [d for d in ds["run_complete"].dims if d not in ("sigma_phi", "shields")]
        self.grains = ds.isel({d: 0 for d in extra}) if extra else ds
        self.ds = ds.mean(extra, keep_attrs=True) if extra else ds
        for name in ("run_digest",):
            if name in self.ds:
                self.ds = self.ds.drop_vars(name)
        self.done = (ds["run_complete"] > 0).any(extra) if extra else ds["run_complete"] > 0
        self.sigmas = [float(s) for s in ds["sigma_phi"].values]
        self.thetas = [float(t) for t in ds["shields"].values]
        lo, hi = min(self.sigmas + [SIGMA_RANGE[0]]), max(self.sigmas + [SIGMA_RANGE[1]])
        self.colour = lambda s: sigma_colour(s, lo, hi)
        self.z = ds["z"].values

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

    def at(self, s, t, grains=False):
        return (self.grains if grains else self.ds).sel(sigma_phi=s, shields=t)

    def sigma_legend(self, ax, **kw):
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color=self.colour(s), lw=2, label=f"$\\sigma_\\phi$ = {s:g}") for s in self.sigmas]
        ax.legend(handles=handles, fontsize="small", **kw)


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


def fig1_beds(st: _Study):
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
        ax.set_title(f"$\\sigma_\\phi$ = {s:g}", fontsize="small", loc="left")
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


def fig2_snapshot(st: _Study, sigma=0.5, theta=0.05, tail_time=2e-3, max_height=0.5):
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
    fig.suptitle(f"Fig. 2. Snapshot at t = {ts:.3g} s, $\\Theta$ = {t:g}, $\\sigma_\\phi$ = {s:g}; "
                 f"tails: the distance moved in {tail_time * 1e3:g} ms"
                 + (f"\n({above} grains above z = {top * 1e3:.3g} mm not shown)" if above else ""))
    return fig


def fig3_wind_and_flux(st: _Study, sigma=0.5, theta=0.04):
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
    a.set_title(f"(a) u(z, t), $\\sigma_\\phi$ = {s:g}, $\\Theta$ = {t:g}", fontsize="small")
    for si in st.sigmas:
        if not st.done_at(si, t):
            continue
        ri = st.at(si, t)
        tt = ri["record_time"].values
        q = ri["flux_series"].values * _rho_p(ri)
        b.plot(tt, q * 1e3, color=st.colour(si), lw=2.2 if si == s else 1.0, alpha=1.0 if si == s else 0.7)
    steady = float(r["window_start"].sel(window=_window(st.ds, "steady")))
    b.axvline(steady, color="k", ls="--", lw=1)
    b.set_xlabel("time t [s]")
    for ax in (a, b):
        ax.xaxis.set_major_locator(MaxNLocator(6))
    b.set_ylabel("mass flux $\\rho_p$ Q(t) [g m$^{-1}$ s$^{-1}$]")
    b.set_title(f"(b) vertically integrated flux, $\\Theta$ = {t:g} (dashed: start of the steady window)",
                fontsize="small")
    st.sigma_legend(b, loc="upper left")
    fig.suptitle("Fig. 3. Coupled wind boundary layer and sediment transport")
    return fig


def _rho_p(r) -> float:
    q, m = r["total_flux"].values, r["mass_flux"].values
    ok = np.isfinite(q) & (q != 0)
    return float(np.median(m[ok] / q[ok])) if ok.any() else 2650.0


def fig4_flux(st: _Study, rho_p_ref=REFERENCE_GRAIN_DENSITY, rho_f_ref=REFERENCE_AIR_DENSITY):
    """Fig. 4: scaled steady flux Q* against Theta, with the wind-tunnel data of Creyssels et al. (2009)."""
    fig = _figure(7, 5)
    ax = fig.add_subplot()
    w = _window(st.ds, "steady")
    for s in st.sigmas:
        q = st.ds["scaled_flux"].sel(sigma_phi=s, window=w).values
        ax.plot(st.thetas, q, "o-", color=st.colour(s), label=f"$\\sigma_\\phi$ = {s:g}")
    ref = reference_flux_data()
    d = ref["diameter"]
    g = REFERENCE_GRAVITY
    theta = rho_f_ref * ref["u_star"] ** 2 / ((rho_p_ref - rho_f_ref) * g * d)
    sref = rho_p_ref / rho_f_ref
    qstar = ref["mass_flux"] / rho_p_ref / (d * math.sqrt((sref - 1) * g * d))
    ax.plot(theta, qstar, "ks", mfc="none", label=f"Creyssels et al. (2009), d = 242 µm\n"
                                                 f"($\\rho_p$ = {rho_p_ref:g} kg m$^{{-3}}$ assumed)")
    ax.set_xlabel("Shields number $\\Theta$")
    ax.set_ylabel("scaled steady flux $Q^* = Q / (d_{50}\\sqrt{(s-1) g d_{50}})$")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.legend(fontsize="small")
    fig.suptitle(f"Fig. 4. Scaled steady transport ({w} window) against the Shields number")
    return fig


def _density_per_phi(frac, st):
    width = float(st.ds.attrs.get("diameter_bin_width_phi", 0.05))
    return frac / width


def fig5_size_distributions(st: _Study, theta_ref=0.04):
    """Fig. 5: size distribution of the bed and of the steady flux, one panel per sigma_phi."""
    n = len(st.sigmas)
    cols = min(3, n)
    rows = math.ceil(n / cols)
    fig = _figure(4 * cols, 3.2 * rows + 0.6)
    axes = np.atleast_1d(fig.subplots(rows, cols, sharex=True, squeeze=False)).ravel()
    d = st.ds["diameter"].values * 1e6
    w = _window(st.ds, "steady")
    t_ref = min(st.thetas, key=lambda t: abs(t - theta_ref))
    for ax, s in zip(axes, st.sigmas):
        r = st.ds.sel(sigma_phi=s)
        done = [t for t in st.thetas if st.done_at(s, t)]
        if not done:
            ax.set_axis_off()
            continue
        r0 = r.sel(shields=done[0])
        ax.plot(d, _density_per_phi(r0["bed_volume_fraction"].values, st), color="k", lw=1.8, label="bed",
                drawstyle="steps-mid")
        ax.plot(d, _density_per_phi(r0["bed_area_fraction"].values, st), color="0.6", lw=1.5,
                label="bed at one speed", drawstyle="steps-mid")
        for t in done:
            f = _density_per_phi(r.sel(shields=t)["transport_fraction"].sel(window=w).values, st)
            main = t == t_ref
            ax.plot(d, f, color=st.colour(s), lw=2 if main else 0.8, alpha=1 if main else 0.35,
                    label=f"flux, $\\Theta$ = {t:g}" if main else None, drawstyle="steps-mid")
        _diameter_axis(ax)
        ax.set_title(f"$\\sigma_\\phi$ = {s:g}", fontsize="small")
        ax.set_xlabel("grain diameter d [µm]")
        ax.set_ylabel("fraction per unit phi [1/phi]")
        ax.legend(fontsize="x-small")
    for ax in axes[n:]:
        ax.set_axis_off()
    fig.suptitle(f"Fig. 5. Size distribution of the bed (black) and of the {w} flux\n(colour: "
                 f"$\\Theta$ = {t_ref:g}; faint: other $\\Theta$; grey: every grain at one speed)")
    return fig


def fig6_d50_vs_sigma(st: _Study):
    """Fig. 6: d50,t against sigma_phi, steady (solid) and transient (dashed), one line per Theta."""
    from matplotlib import colormaps

    fig = _figure(7.5, 5)
    ax = fig.add_subplot()
    cmap = colormaps["Greys"]
    windows = [str(w) for w in st.ds["window"].values]
    for i, t in enumerate(st.thetas):
        shade = cmap(0.35 + 0.65 * (i + 1) / len(st.thetas))
        for w, ls in (("steady", "-"), ("transient", "--")):
            if w not in windows:
                continue
            y = st.ds["d50_transport"].sel(shields=t, window=w).values * 1e6
            ax.plot(st.sigmas, y, ls, color=shade, lw=1.4, label=f"$\\Theta$ = {t:g}" if w == "steady" else None)
            ax.scatter(st.sigmas, y, c=[st.colour(s) for s in st.sigmas], s=30 if w == "steady" else 18,
                       zorder=3, edgecolors="k", linewidths=0.4)
    d50 = float(np.nanmean(st.ds["d50_nominal"].values))
    ax.axhline(d50 * 1e6, color="k", ls=":", lw=1, label="d50,b")
    ax.set_xlabel("standard deviation of the bed $\\sigma_\\phi$ [phi]")
    ax.set_ylabel("median diameter in transport $d_{50,t}$ [µm]")
    ax.legend(fontsize="small", ncol=2)
    fig.suptitle("Fig. 6. d50,t against $\\sigma_\\phi$: steady (solid) and transient (dashed)\n"
                 "markers coloured by $\\sigma_\\phi$")
    return fig


def _profile_mask(q, fraction=1e-3):
    q = np.asarray(q, float)
    top = np.nanmax(q) if np.isfinite(q).any() else np.nan
    return np.isfinite(q) & (q > fraction * top) if np.isfinite(top) and top > 0 else np.zeros(q.shape, bool)


def fig7_d50_vs_height(st: _Study, theta_ref=0.04):
    """Fig. 7: steady d50,t against height, one line per sigma_phi (heights where q > 1e-3 max q)."""
    fig = _figure(7, 5.5)
    ax = fig.add_subplot()
    w = _window(st.ds, "steady")
    t_ref = min(st.thetas, key=lambda t: abs(t - theta_ref))
    zmax = 0.0
    for s in st.sigmas:
        for t in st.thetas:
            if not st.done_at(s, t):
                continue
            r = st.ds.sel(sigma_phi=s, shields=t, window=w)
            ok = _profile_mask(r["flux_profile"].values) & np.isfinite(r["d50_transport_profile"].values)
            if not ok.any():
                continue
            main = t == t_ref
            ax.plot(r["d50_transport_profile"].values[ok] * 1e6, st.z[ok] * 1e3, color=st.colour(s),
                    lw=2 if main else 0.7, alpha=1 if main else 0.3,
                    label=f"$\\sigma_\\phi$ = {s:g}" if main else None)
            zmax = max(zmax, float(st.z[ok].max()))
    ax.set_xlabel("median diameter in transport $d_{50,t}(z)$ [µm]")
    ax.set_ylabel("height z [mm]")
    if zmax > 0:
        ax.set_ylim(0, zmax * 1e3 * 1.02)
    ax.legend(fontsize="small")
    fig.suptitle(f"Fig. 7. Vertical structure of d50,t, {w} ($\\Theta$ = {t_ref:g}; faint: other $\\Theta$)")
    return fig


def fig8_flux_profiles(st: _Study):
    """Fig. 8: q(z) per sigma_phi, one panel per Theta; (a) steady, (b) transient."""
    windows = [w for w in ("steady", "transient") if w in [str(x) for x in st.ds["window"].values]]
    n = len(st.thetas)
    fig = _figure(min(2.3 * n + 1, 18), 3.4 * len(windows) + 0.6)
    axes = fig.subplots(len(windows), n, sharey=True, squeeze=False)
    zmax = 0.0
    for row, w in enumerate(windows):
        for col, t in enumerate(st.thetas):
            ax = axes[row, col]
            for s in st.sigmas:
                if not st.done_at(s, t):
                    continue
                q = st.ds["flux_profile"].sel(sigma_phi=s, shields=t, window=w).values
                ok = _profile_mask(q, 1e-4)
                if ok.any():
                    ax.plot(q[ok], st.z[ok] * 1e3, color=st.colour(s), lw=1.4)
                    zmax = max(zmax, float(st.z[ok].max()))
            ax.set_xscale("log")
            ax.set_title(f"({'ab'[row]}) {w}, $\\Theta$ = {t:g}", fontsize="small")
            ax.set_xlabel("q(z) [m/s]")
            if col == 0:
                ax.set_ylabel("height z [mm]")
    if zmax > 0:
        axes[0, 0].set_ylim(0, zmax * 1e3 * 1.02)
    st.sigma_legend(axes[0, -1], loc="upper right")
    fig.suptitle("Fig. 8. Vertical flux profiles q(z)\n(a) steady, (b) the whole run including the transient")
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
                 rho_p_ref=REFERENCE_GRAIN_DENSITY, rho_f_ref=REFERENCE_AIR_DENSITY, dpi=150) -> list[Path]:
    """Write Figures 1-8 (or those numbered in ``figures``) as ``outdir/figN_<name>.<format>``.

    ``source`` is a campaign folder (its ``summary.nc``, built first if it is
    missing) or a summary file. Returns the paths written.
    """
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        from ..core.errors import SceneError

        raise SceneError("figures", str(source), "need matplotlib: install saltation[plot]") from None
    source = Path(source)
    if source.is_dir():
        path = source / "summary.nc"
        if not path.is_file():
            from .summary import write_summary

            write_summary(source)
    else:
        path = source
    if not path.is_file():
        from ..core.errors import SceneError

        raise SceneError("DIR", str(source), "expected a campaign folder or a summary.nc")
    with xr.open_dataset(path, engine="netcdf4") as ds:
        ds = ds.load()
    st = _Study(ds)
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
