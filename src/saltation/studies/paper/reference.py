"""The wind-tunnel flux of Creyssels et al. (2009) that Fig. 4 and the flux level compare with, and the densities
assumed to scale it (the data file does not give the grain density of the experiment: docs/campaigns.md, Reference
data); the other public renderings of the same experiment (:data:`FLUX_SOURCES`), and the paper's own model points
of Fig. 4 as digitised (:func:`paper_fig4_points`).

Each source is a file of ``data/reference/`` whose header says where its numbers come from:

``creyssels2009-digitised``  ``creyssels2009_flux.csv``: (u*, Q) digitised in public code (the project's
                             ``shared/data``); its grain density not given (2650 kg/m^3 assumed by default)
``creyssels2009-table``      ``creyssels2009_table.csv``: the experiment's tabulated (u*, Q) as quoted in
                             public code, scaled with rho_p = 2500 and rho_f = 1.2365 kg/m^3 quoted beside them
``creyssels2009-table-scaled`` the same table's own scaled columns (Theta, Q*) as quoted with it
``creyssels2009-scaled``     ``creyssels2009_scaled.csv``: (Theta, Q*) read in scaled form from a public figure
                             script; the densities of its scaling not stated

>>> th, q = scaled_source("creyssels2009-table")     # (u*, Q) through Eq. 16 and Q* with 2500 / 1.2365 kg/m^3
>>> round(float(th[0]), 4), round(float(q[0]), 5)   # the first row's quoted Theta 0.012, Q* 0.00396
(0.012, 0.00396)
"""

from __future__ import annotations

import csv
import io
from importlib import resources

import numpy as np

#: Grain and air density used to scale the Creyssels et al. (2009) data (see the module docstring).
REFERENCE_GRAIN_DENSITY = 2650.0
REFERENCE_AIR_DENSITY = 1.225
REFERENCE_GRAVITY = 9.81


def reference_flux_data() -> dict:
    """The Creyssels et al. (2009) data: ``{"u_star": m/s, "mass_flux": kg/m/s, "diameter": m, "header": str}``."""
    text = (resources.files("saltation") / "data" / "reference" / "creyssels2009_flux.csv").read_text()
    header = "\n".join(line for line in text.splitlines() if line.startswith("#"))
    rows = [r for r in csv.reader(io.StringIO("\n".join(line for line in text.splitlines()
                                                            if not line.startswith("#")))) if r]
    u = np.array([float(r[0]) for r in rows[1:]])
    q = np.array([float(r[1]) for r in rows[1:]]) * 1e-3  # g/m/s -> kg/m/s
    return {"u_star": u, "mass_flux": q, "diameter": 242e-6, "header": header}


#: The public renderings of the Creyssels et al. (2009) flux: name -> (file, kind, grain density, air density,
#: a one-line provenance). ``kind`` is "dimensional" (u* [m/s], Q [g/m/s] in the first two columns), "scaled" (Theta,
#: Q*) or "table-scaled" (Theta, Q* in the third and fourth); a density of
#: None is not given by the source (the caller's assumption is used).
FLUX_SOURCES = {
    "creyssels2009-digitised": ("creyssels2009_flux.csv", "dimensional", None, None,
                                "digitised (u*, Q) in public code, as the project's shared data"),
    "creyssels2009-table": ("creyssels2009_table.csv", "dimensional", 2500.0, 1.2365,
                            "the experiment's tabulated (u*, Q) as quoted in public code, rho_p 2500 kg/m^3"),
    "creyssels2009-table-scaled": ("creyssels2009_table.csv", "table-scaled", None, None,
                                   "the same table's own scaled columns (Theta, Q*) as quoted"),
    "creyssels2009-scaled": ("creyssels2009_scaled.csv", "scaled", None, None,
                             "(Theta, Q*) read in scaled form from a public figure script"),
}
#: The experiment's grain diameter [m] (Creyssels et al. 2009).
CREYSSELS_DIAMETER = 242e-6


def _csv_rows(name: str) -> list[list[float]]:
    text = (resources.files("saltation") / "data" / "reference" / name).read_text()
    rows = [r for r in csv.reader(io.StringIO("\n".join(line for line in text.splitlines()
                                                          if not line.startswith("#")))) if r]
    return [[float(x) for x in r] for r in rows[1:]]


def scaled_source(name: str, rho_p: float | None = None, rho_f: float | None = None,
                  g: float = REFERENCE_GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """One source of :data:`FLUX_SOURCES` as (Theta, Q*), sorted by Theta.

    Dimensional sources are scaled with Eq. 16, Theta = rho_f u*^2 / ((rho_p - rho_f) g d), and
    Q* = (Q / rho_p) / (d sqrt((s - 1) g d)), s = rho_p / rho_f, d = 242 um; the densities are the source's own
    where it gives them, else ``rho_p`` / ``rho_f`` (default :data:`REFERENCE_GRAIN_DENSITY`,
    :data:`REFERENCE_AIR_DENSITY`). A given ``rho_p`` overrides the source's. Scaled sources are returned as read.
    """
    if name not in FLUX_SOURCES:
        from ...core.errors import SceneError
        raise SceneError("flux source", name, "expected one of " + ", ".join(FLUX_SOURCES))
    fname, kind, src_rho_p, src_rho_f, _ = FLUX_SOURCES[name]
    rows = np.array(_csv_rows(fname))
    if kind == "scaled":
        theta, q = rows[:, 0], rows[:, 1]
    elif kind == "table-scaled":
        theta, q = rows[:, 2], rows[:, 3]
    else:
        rp = rho_p if rho_p is not None else (src_rho_p if src_rho_p is not None else REFERENCE_GRAIN_DENSITY)
        rf = rho_f if rho_f is not None else (src_rho_f if src_rho_f is not None else REFERENCE_AIR_DENSITY)
        d = CREYSSELS_DIAMETER
        u, m = rows[:, 0], rows[:, 1] * 1e-3
        theta = rf * u ** 2 / ((rp - rf) * g * d)
        q = m / rp / (d * np.sqrt((rp / rf - 1.0) * g * d))
    order = np.argsort(theta)
    return theta[order], q[order]


def source_density(name: str, rho_p: float | None = None) -> float | None:
    """The grain density [kg/m^3] a dimensional source is scaled with (None for a scaled source)."""
    _, kind, src_rho_p, _, _ = FLUX_SOURCES[name]
    if kind != "dimensional":
        return None
    return rho_p if rho_p is not None else (src_rho_p if src_rho_p is not None else REFERENCE_GRAIN_DENSITY)


def paper_fig4_points() -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """The paper's own model points of Fig. 4 (``campmans2022_fig4.csv``, digitised): sigma_phi -> (Theta, Q*)."""
    rows = np.array(_csv_rows("campmans2022_fig4.csv"))
    out = {}
    for s in np.unique(rows[:, 0]):
        sel = rows[rows[:, 0] == s]
        out[float(s)] = (sel[:, 1], sel[:, 2])
    return out
