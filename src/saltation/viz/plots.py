"""The quick-look figures of one run file (``saltation plot``; docs/visualisation.md).

Each ``draw_*`` function takes a run Dataset (:func:`saltation.io.runfile.open_run`) and a
Figure and draws one figure; :func:`plot_run` writes them all as PNG (and PDF).

========================  =============================================================
``wind_speed``            u(z, t) as a colour map over time and height, and a few profiles
``flux``                  Q(t), the instantaneous flux, with the window means of Eq. 14
``flux_profile``          q(z), the time-averaged flux profile of each window
``d50_profile``           d50,t(z), the flux-weighted median diameter with height (Eq. 15)
``size_distribution``     the size distribution of the bed (by volume) and of the
                          transport (by flux), per size class and cumulative
========================  =============================================================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.atomic import replacing
from ..io.runfile import scene_value
from . import style

MM = 1e3  # m -> mm
UM = 1e6  # m -> µm

def _title(fig, ds, what):
    name = ds.encoding.get("source")
    name = Path(name).name if name else "run"
    state = "" if int(ds.attrs.get("complete", 1)) else ", incomplete"
    fig.suptitle(f"{what} ({name}: {float(ds.attrs.get('simulated_time_s', np.nan)):.3g} s simulated{state})")


def _windows(ds):
    """(name, index, colour) of the windows that hold samples (``window_length`` > 0)."""
    names = [str(w) for w in ds["window"].values]
    colours = style.window_colours(len(names))
    lengths = np.asarray(ds["window_length"].values, dtype=float)
    return [(w, i, colours[i]) for i, w in enumerate(names) if lengths[i] > 0]


def _window_label(ds, i, name):
    t0 = float(ds["window_start"].values[i])
    t1 = float(ds["window_end"].values[i])
    return f"{name} ({t0:.3g}-{t1:.3g} s)"


def _plain_log(axis):
    """Ticks 1, 2, 5 x 10^k written as plain numbers on a logarithmic axis."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def _no_data(ax, text):
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", color=style.GREY)


def _edges(c):
    """Cell edges around the centres ``c`` (midpoints; half a spacing beyond the ends)."""
    c = np.asarray(c, dtype=float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5]) if c[0] == 0 else c[0] * np.array([0.9, 1.1])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def _top(ds, profile, floor=0.005):
    """A height [m] that shows where ``profile`` (window, z) is non-zero / defined, with some margin."""
    z = ds["z"].values
    ok = np.isfinite(profile) & (profile != 0)
    if not ok.any():
        return min(float(z[-1]), 0.02)
    return min(float(z[-1]), max(floor, 1.15 * float(z[np.nonzero(ok.any(axis=0))[0].max()])))


def draw_wind_speed(ds, fig):
    """u(z, t) over time and (logarithmic) height, and up to six profiles at evenly spaced times."""
    import matplotlib

    t = ds["time"].values
    z = ds["z"].values
    u = ds["wind_speed"].values
    above = z > 0  # u = 0 at z = 0 (no slip), not on a logarithmic axis
    ax_map, ax_prof = fig.subplots(1, 2, width_ratios=[2.2, 1], sharey=True)
    z_edges = _edges(z[above])
    z_edges[0] = max(z_edges[0], 0.5 * z[above][0])
    mesh = ax_map.pcolormesh(_edges(t), z_edges * MM, u[:, above].T, shading="flat", rasterized=True)
    fig.colorbar(mesh, ax=ax_map, label="wind speed u [m/s]", pad=0.01)
    ax_map.set_yscale("log")
    _plain_log(ax_map.yaxis)
    ax_map.set_xlabel("time t [s]")
    ax_map.set_ylabel("height z [mm]")
    ax_map.set_title("u(z, t)")
    ax_map.grid(False)
    picks = np.unique(np.linspace(0, len(t) - 1, min(6, len(t))).round().astype(int))
    cmap = matplotlib.colormaps["plasma"]
    for j, k in enumerate(picks):
        ax_prof.plot(u[k, above], z[above] * MM, color=cmap(0.85 * j / max(1, len(picks) - 1)),
                     label=f"t = {t[k]:.3g} s")
    zb = float(ds.attrs.get("bed_surface_z", np.nan))
    if np.isfinite(zb) and zb > 0:
        for ax in (ax_map, ax_prof):
            ax.axhline(zb * MM, color=style.GREY, ls="--", lw=0.8)
        ax_prof.text(0.98, zb * MM, " bed surface z_b", transform=ax_prof.get_yaxis_transform(), ha="right",
                     va="bottom", color=style.GREY, fontsize=7)
    ax_prof.set_xlabel("wind speed u [m/s]")
    ax_prof.set_title("profiles u(z)")
    ax_prof.legend(loc="upper left")
    _title(fig, ds, "Wind speed")


def draw_flux(ds, fig):
    """The instantaneous flux Q(t) (records of the profile recorder) and each window's mean (Eq. 14)."""
    ax = fig.subplots()
    t = ds["time"].values
    q = ds["flux"].values
    ax.plot(t, q, color="k", marker="." if len(t) < 40 else None, label="instantaneous Q(t)")
    for name, i, colour in _windows(ds):
        t0 = float(ds["window_start"].values[i])
        t1 = float(ds["window_end"].values[i])
        qm = float(ds["total_flux"].values[i])
        ax.hlines(qm, t0, t1, colors=colour, linestyles="--",
                  label=f"mean over {_window_label(ds, i, name)}: {qm:.3g} m$^2$/s")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("volume flux per unit width Q [m$^2$/s]")
    try:
        rho = scene_value(ds, "grains.density", "[mass]/[length]^3")
    except Exception:  # a scene without the key: no mass-flux axis
        rho = None
    if rho:
        sec = ax.secondary_yaxis("right", functions=(lambda v: v * rho * 1e3, lambda m: m / (rho * 1e3)))
        sec.set_ylabel("mass flux [g/m/s]")
    ax.legend(loc="best")
    _title(fig, ds, "Flux")


def draw_flux_profile(ds, fig):
    """q(z) of each window with samples, on a logarithmic flux axis (its positive part)."""
    ax = fig.subplots()
    z = ds["z"].values
    qz = ds["flux_profile"].values
    windows = _windows(ds)
    drawn = False
    for name, i, colour in windows:
        q = np.where(qz[i] > 0, qz[i], np.nan)
        if np.isfinite(q).any():
            ax.plot(q, z * MM, color=colour, label=_window_label(ds, i, name))
            drawn = True
    if drawn:
        ax.set_xscale("log")
        ax.legend(loc="upper right")
    else:
        _no_data(ax, "no window with positive flux")
    ax.set_ylim(0, _top(ds, qz[[i for _, i, _ in windows]] if windows else qz[:0]) * MM)
    ax.set_xlabel("volume flux density q [m/s]")
    ax.set_ylabel("height z [mm]")
    _title(fig, ds, "Flux profile q(z)")


def draw_d50_profile(ds, fig):
    """d50,t(z) of each window, with d50 of the bed and d50,t of the whole transport."""
    ax = fig.subplots()
    z = ds["z"].values
    prof = ds["d50_transport_profile"].values
    windows = _windows(ds)
    d50_bed = float(ds["d50_bed"].values)
    if np.isfinite(d50_bed):
        ax.axvline(d50_bed * UM, color=style.BED, ls="--", lw=1.0, label=f"bed d50 = {d50_bed * UM:.0f} µm")
    drawn = False
    for name, i, colour in windows:
        if np.isfinite(prof[i]).any():
            ax.plot(prof[i] * UM, z * MM, color=colour, label=f"d50,t(z), {_window_label(ds, i, name)}")
            drawn = True
        d50t = float(ds["d50_transport"].values[i])
        if np.isfinite(d50t):
            ax.axvline(d50t * UM, color=colour, ls=":", lw=1.0, label=f"d50,t = {d50t * UM:.0f} µm ({name})")
    if not drawn:
        _no_data(ax, "no window with flux samples")
    ax.set_ylim(0, _top(ds, prof[[i for _, i, _ in windows]] if windows else prof[:0]) * MM)
    ax.set_xlabel("median diameter [µm]")
    ax.set_ylabel("height z [mm]")
    ax.legend(loc="best")
    _title(fig, ds, "Median diameter of the flux with height")


def draw_size_distribution(ds, fig):
    """Bed (volume of the mobile grains) against transport (grain flux Q_i / Q) per size class and cumulative."""
    d = np.asarray(ds["grain_diameter"].values, dtype=float)
    mobile = np.asarray(ds["grain_fixed"].values) == 0
    ax_f, ax_c = fig.subplots(1, 2)
    dm = d[mobile]
    if dm.size == 0:
        for ax in (ax_f, ax_c):
            _no_data(ax, "no mobile grains")
        _title(fig, ds, "Size distribution")
        return
    lo, hi = dm.min(), dm.max()
    if hi <= lo * 1.001:
        lo, hi = lo / 1.05, hi * 1.05
    bins = np.geomspace(lo, hi * (1 + 1e-9), int(np.clip(np.sqrt(dm.size), 5, 30)) + 1)
    order = np.argsort(dm, kind="stable")
    curves = [("bed (volume of mobile grains)", dm**3, style.BED, "-")]
    for name, i, colour in _windows(ds):
        qi = np.asarray(ds["grain_flux"].values[i], dtype=float)[mobile]
        if np.sum(qi) > 0:
            curves.append((f"transport (flux), {_window_label(ds, i, name)}", qi, colour, "-"))
    for label, w, colour, ls in curves:
        frac, _ = np.histogram(dm, bins=bins, weights=w / np.sum(w))
        ax_f.stairs(frac, bins * UM, color=colour, ls=ls, lw=1.3, label=label)
        cum = np.cumsum(w[order]) / np.sum(w)
        ax_c.step(dm[order] * UM, cum, where="post", color=colour, ls=ls, label=label)
    ax_c.axhline(0.5, color=style.GREY, lw=0.8, ls=":")
    for ax in (ax_f, ax_c):
        ax.set_xscale("log")
        _plain_log(ax.xaxis)
        ax.set_xlabel("grain diameter d [µm]")
    ax_f.set_ylabel("fraction per size class [1]")
    ax_c.set_ylabel("cumulative fraction [1]")
    ax_f.set_title("per size class (log-spaced)")
    ax_c.set_title("cumulative (0.5: d50)")
    ax_f.legend(loc="upper left", fontsize=7)
    if len(curves) == 1:
        _no_data(ax_c, "no window with positive transport")
    _title(fig, ds, "Size distribution of bed and transport")


#: figure name -> (draw function, variables it needs beyond those of every run file, figure size [in])
FIGURES = {
    "wind_speed": (draw_wind_speed, ("time", "wind_speed"), (9.0, 4.2)),
    "flux": (draw_flux, ("time", "flux"), (6.4, 4.2)),
    "flux_profile": (draw_flux_profile, (), (6.4, 4.2)),
    "d50_profile": (draw_d50_profile, (), (6.4, 4.2)),
    "size_distribution": (draw_size_distribution, (), (9.0, 4.2)),
}


def unavailable(ds):
    """``{figure: reason}`` of the figures that cannot be drawn from ``ds`` (missing records)."""
    out = {}
    for name, (_, needs, _) in FIGURES.items():
        missing = [v for v in needs if v not in ds.variables]
        if missing:
            out[name] = f"no {', '.join(missing)} in the run file (a run without the profile recorder)"
    return out


def plot_run(ds, folder, formats=("png", "pdf")) -> tuple[list[Path], dict]:
    """Write every figure :data:`FIGURES` that ``ds`` can give into ``folder``.

    Returns the paths written and ``{figure: reason}`` of the figures left out.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    skipped = unavailable(ds)
    written = []
    with style.styled():
        for name, (draw, _, size) in FIGURES.items():
            if name in skipped:
                continue
            fig = style.figure(*size)
            draw(ds, fig)
            for fmt in formats:
                path = folder / f"{name}.{fmt}"
                with replacing(path) as tmp:
                    fig.savefig(tmp, format=fmt)
                written.append(path)
    return written, skipped
