"""The wind-tunnel flux of Creyssels et al. (2009) that Fig. 4 and the flux level compare with, and the densities
assumed to scale it (the data file does not give the grain density of the experiment: docs/campaigns.md, Reference
data)."""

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
