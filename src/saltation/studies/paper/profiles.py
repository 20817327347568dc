"""Integrals and fits of a vertical flux profile q(z), as the findings, the flux level and the height profiles use them."""

from __future__ import annotations

import math

import numpy as np


def layer_integral(z, q, lo, hi) -> float:
    """Integral of q(z), linear between the nodes ``z``, from exactly ``lo`` to exactly ``hi`` (inside the grid)."""
    z = np.asarray(z, float)
    q = np.asarray(q, float)
    inside = (z > lo) & (z < hi)
    zz = np.concatenate([[lo], z[inside], [hi]])
    qq = np.concatenate([[np.interp(lo, z, q)], q[inside], [np.interp(hi, z, q)]])
    return float(np.trapezoid(qq, zz))


def efold_height(h, qz, lo=0.02, hi=0.06) -> float:
    """The e-folding height [m] of q(z) over heights ``h`` between ``lo`` and ``hi`` (a straight line fitted to
    log q where q > 0; NaN with fewer than 4 such heights)."""
    sel = (h > lo) & (h < hi) & (qz > 0)
    if sel.sum() > 3:
        return -1.0 / np.polyfit(h[sel], np.log(qz[sel]), 1)[0]
    return math.nan
