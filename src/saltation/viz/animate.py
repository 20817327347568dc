"""An animation of the grains and the wind, one frame per snapshot (``saltation animate``).

Left: the grains as circles at their true size in the x-z plane (aspect 1), mobile grains
coloured by diameter, fixed grains grey; a grain cut by the periodic boundary is drawn on both
sides. Right, on the same height axis: the wind profile u(z) of the profile record nearest in
time to the snapshot. GIF through matplotlib's PillowWriter (no ffmpeg needed); MP4 through
its FFMpegWriter when ffmpeg is on the PATH.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from ..core.errors import SceneError
from ..core.atomic import replacing
from ..io.runfile import scene_value
from . import style

MM = 1e3
UM = 1e6

#: file suffix -> matplotlib writer name
WRITERS = {".gif": "pillow", ".mp4": "ffmpeg"}


def check_target(path):
    """Raise a one-line :class:`SceneError` (``-o = "FILE": ...``) for a file this machine cannot write."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in WRITERS:
        raise SceneError("-o", str(path), "expected an animation file name ending in .gif or .mp4")
    if suffix == ".mp4":
        style.require()
        from matplotlib import animation

        if not animation.writers.is_available("ffmpeg"):
            raise SceneError("-o", str(path), "expected ffmpeg on the PATH to write .mp4 (not found); "
                                              "write a .gif instead")


def default_height(ds) -> float:
    """The top of the view [m]: above the highest grain of any snapshot, within the flow grid."""
    d = ds["grain_diameter"].values
    tops = ds["grain_z"].values + 0.5 * d[None, :]
    top = float(np.nanmax(tops)) if tops.size else 0.0
    return float(min(max(1.08 * top, 2e-3), ds["z"].values[-1]))


def animate_run(ds, path, fps: float = 10.0, zmax: float | None = None, dpi: int = 100,
                progress: bool = True) -> Path:
    """Write the animation of ``ds`` (a run Dataset with snapshots) to ``path`` (.gif or .mp4)."""
    path = Path(path)
    check_target(path)
    with style.styled():
        return _animate(ds, path, fps, zmax, dpi, progress)


def _animate(ds, path, fps, zmax, dpi, progress):
    from matplotlib import animation
    from matplotlib.collections import EllipseCollection
    from matplotlib.colors import Normalize

    lx = scene_value(ds, "domain.length", "[length]")
    zmax = default_height(ds) if zmax is None else float(zmax)
    d = np.asarray(ds["grain_diameter"].values, dtype=float)
    fixed = np.asarray(ds["grain_fixed"].values) != 0
    ts = np.asarray(ds["snapshot_time"].values, dtype=float)
    gx = ds["grain_x"].values
    gz = ds["grain_z"].values
    has_wind = "wind_speed" in ds.variables and "time" in ds.variables
    zlow = -0.5 * float(d.max()) if d.size else 0.0

    # the grain panel is lx wide and (zmax - zlow) high at aspect 1: size the figure after it
    ratio = (zmax - zlow) / lx
    panel_w = float(np.clip(4.8 / max(ratio, 1e-9), 2.5, 6.0)) if ratio > 1 else 6.0
    panel_h = float(np.clip(panel_w * ratio, 2.0, 8.0))
    width = panel_w + (2.4 if has_wind else 0.0) + 1.2
    fig = style.figure(width, panel_h + 1.6)  # title and colour bar
    if has_wind:
        ax, ax_u = fig.subplots(1, 2, width_ratios=[panel_w, 2.0], sharey=True)
    else:
        ax, ax_u = fig.subplots(), None
    ax.set_aspect("equal")
    ax.set_xlim(0, lx * MM)
    ax.set_ylim(zlow * MM, zmax * MM)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("height z [mm]")
    ax.grid(False)

    shifts = np.array([-lx, 0.0, lx]) * MM  # periodic copies: a grain cut by x = 0 or x = Lx shows on both sides

    def offsets(k, sel):
        x = gx[k, sel] * MM
        z = gz[k, sel] * MM
        return np.column_stack([np.concatenate([x + s for s in shifts]), np.tile(z, shifts.size)])

    def circles(sel, **kw):
        dd = np.tile(d[sel] * MM, shifts.size)
        return EllipseCollection(dd, dd, np.zeros_like(dd), units="xy", offsets=offsets(0, sel),
                                 offset_transform=ax.transData, linewidths=0, **kw)

    mobile = ~fixed
    dm = d[mobile]
    coll_m = circles(mobile, cmap="viridis")
    if dm.size:
        lo, hi = float(dm.min()) * UM, float(dm.max()) * UM
        coll_m.set_norm(Normalize(lo, hi if hi > lo else lo + 1.0))
        coll_m.set_array(np.tile(dm * UM, shifts.size))
    ax.add_collection(coll_m)
    coll_f = circles(fixed, facecolors=style.GREY)
    ax.add_collection(coll_f)
    if dm.size:
        fig.colorbar(coll_m, ax=ax, label="grain diameter d [µm]", location="bottom", shrink=0.8, pad=0.02,
                     aspect=30)
    title = fig.suptitle("")

    line = label = None
    if has_wind:
        tu = np.asarray(ds["time"].values, dtype=float)
        z = ds["z"].values
        u = ds["wind_speed"].values
        show = z <= zmax
        umax = float(np.nanmax(u[:, show])) if show.any() else 1.0
        ax_u.set_xlim(0, 1.05 * umax if umax > 0 else 1.0)
        ax_u.set_xlabel("wind speed u [m/s]")
        ax_u.set_title("u(z)")
        (line,) = ax_u.plot(u[0], z * MM, color="k")
        label = ax_u.text(0.97, 0.02, "", transform=ax_u.transAxes, ha="right", va="bottom", fontsize=7,
                          color=style.GREY)

    n = len(ts)
    name = path.name

    def update(k):
        coll_m.set_offsets(offsets(k, mobile))
        coll_f.set_offsets(offsets(k, fixed))
        title.set_text(f"t = {ts[k]:.4f} s   (snapshot {k + 1}/{n})")
        if has_wind:
            j = int(np.argmin(np.abs(tu - ts[k])))
            line.set_data(u[j], z * MM)
            label.set_text(f"profile at t = {tu[j]:.4f} s")
        return ()

    def report(i, total):
        if progress:
            sys.stderr.write(f"\ranimate: frame {i + 1}/{total or n} -> {name}   ")
            sys.stderr.flush()

    anim = animation.FuncAnimation(fig, update, frames=n, interval=1000.0 / fps, blit=False, repeat=False,
                                   cache_frame_data=False)
    writer = animation.writers[WRITERS[path.suffix.lower()]](fps=fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:
        # the writer picks the format from the name: keep the suffix on the temporary file
        work = tmp.with_name(tmp.name + path.suffix)
        try:
            anim.save(work, writer=writer, dpi=dpi, progress_callback=report)
            work.replace(tmp)
        finally:
            if work.exists():
                work.unlink()
    if progress:
        sys.stderr.write("\n")
    return path
