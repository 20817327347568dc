"""One look for every figure: sizes, fonts, colours; and the figure factory (no pyplot, no GUI)."""

from __future__ import annotations

import contextlib

from ..core.errors import SaltationError

#: matplotlib rc settings shared by every figure of ``saltation plot`` and ``saltation animate``
RC = {
    "figure.dpi": 100,
    "savefig.dpi": 150,
    "font.size": 9,
    "axes.titlesize": 9,
    "axes.labelsize": 9,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.3,
    "image.cmap": "viridis",
}

#: colour of fixed grains and of the bed distribution
GREY = "0.55"
BED = "0.25"


def require():
    """Raise a one-line :class:`SaltationError` when matplotlib (extra ``plot``) is missing."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise SaltationError("plotting needs matplotlib: python -m pip install 'saltation[plot]'") from None


@contextlib.contextmanager
def styled():
    """``with styled(): ...`` draws with :data:`RC`."""
    require()
    import matplotlib

    with matplotlib.rc_context(RC):
        yield


def figure(width=6.4, height=4.0, **kwargs):
    """A Figure with an Agg canvas (works without a display)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), layout="constrained", **kwargs)
    FigureCanvasAgg(fig)
    return fig


def window_colours(n):
    """One colour per averaging window, the same in every figure."""
    import matplotlib

    cycle = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    return [cycle[i % len(cycle)] for i in range(n)]
