"""The post-processing commands of ``saltation``: ``plot``, ``animate`` and ``export-vtk``.

    saltation plot RUN.nc [-o DIR] [--format png pdf]
    saltation animate RUN.nc [-o FILE.gif|FILE.mp4] [--fps N] [--zmax LENGTH] [--dpi N]
    saltation export-vtk RUN.nc [-o DIR]

``add_commands`` registers them on the subparsers of :func:`saltation.cli.build_parser`; nothing
here imports matplotlib or meshio until a command runs. Errors a user can cause (a missing file,
a file that is not a run, a missing optional dependency) are :class:`SaltationError`.
"""

from __future__ import annotations

import sys
from pathlib import Path


def _near(run, suffix):
    """``OUT.nc`` -> ``OUT<suffix>`` beside it."""
    run = Path(run)
    return run.with_name(run.stem + suffix)


def cmd_plot(args):
    from ..io.runfile import open_run
    from .plots import plot_run
    from .style import require

    require()
    ds = open_run(args.run)
    folder = Path(args.output) if args.output else _near(args.run, ".plots")
    written, skipped = plot_run(ds, folder, formats=tuple(args.format))
    for name, reason in skipped.items():
        sys.stderr.write(f"plot: {name} left out: {reason}\n")
    print(f"{folder}: {len(written)} files ({', '.join(sorted({p.stem for p in written}))}; "
          f"{', '.join(args.format)})")
    return 0


def cmd_animate(args):
    from ..core.errors import SceneError
    from ..io.runfile import SNAPSHOTS, open_run
    from ..core.units import UnitParseError, to_si
    from .animate import animate_run, check_target
    from .style import require

    require()
    out = Path(args.output) if args.output else _near(args.run, ".gif")
    check_target(out)
    zmax = None
    if args.zmax is not None:
        try:
            zmax = to_si(args.zmax, "[length]")
        except UnitParseError:
            zmax = -1.0
        if not zmax > 0:
            raise SceneError("--zmax", args.zmax, "expected a length [length] > 0 m, e.g. \"20 mm\"")
    if not args.fps > 0:
        raise SceneError("--fps", args.fps, "expected a frame rate > 0")
    ds = open_run(args.run, need=SNAPSHOTS)
    path = animate_run(ds, out, fps=args.fps, zmax=zmax, dpi=args.dpi, progress=not args.quiet)
    print(f"{path}: {ds.sizes['snapshot']} frames at {args.fps:g} frames/s")
    return 0


def cmd_export_vtk(args):
    from ..io import vtk
    from ..io.runfile import SNAPSHOTS, open_run

    vtk.require()
    ds = open_run(args.run, need=SNAPSHOTS)
    folder = Path(args.output) if args.output else vtk.default_folder(args.run)
    pvd = vtk.export_vtk(ds, folder, stem=Path(args.run).stem, progress=not args.quiet)
    print(f"{pvd}: {ds.sizes['snapshot']} snapshots of {ds.sizes['grain']} grains")
    return 0


def add_commands(sub):
    """Add ``plot``, ``animate`` and ``export-vtk`` to the argparse subparsers ``sub``."""
    p = sub.add_parser("plot", help="write the quick-look figures of a run file (PNG and PDF)")
    p.add_argument("run", metavar="RUN.nc", help="run file written by saltation run")
    p.add_argument("-o", "--output", default=None, metavar="DIR", help="folder for the figures (default: RUN.plots)")
    p.add_argument("--format", nargs="+", default=["png", "pdf"], choices=["png", "pdf", "svg"],
                   help="file formats (default: png pdf)")
    p.set_defaults(func=cmd_plot)
    p = sub.add_parser("animate", help="animate the grain snapshots of a run file with the wind profile")
    p.add_argument("run", metavar="RUN.nc", help="run file written by saltation run")
    p.add_argument("-o", "--output", default=None, metavar="FILE",
                   help="FILE.gif (Pillow) or FILE.mp4 (needs ffmpeg) (default: RUN.gif)")
    p.add_argument("--fps", type=float, default=10.0, help="frames (snapshots) per second (default: 10)")
    p.add_argument("--zmax", default=None, metavar="LENGTH",
                   help='top of the view, e.g. "20 mm" (default: above the highest grain)')
    p.add_argument("--dpi", type=int, default=100, help="resolution (default: 100)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_animate)
    p = sub.add_parser("export-vtk", help="write the grain snapshots of a run file as VTK files for ParaView")
    p.add_argument("run", metavar="RUN.nc", help="run file written by saltation run")
    p.add_argument("-o", "--output", default=None, metavar="DIR",
                   help="folder for the .vtu files and the .pvd collection (default: RUN.vtk)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=cmd_export_vtk)
