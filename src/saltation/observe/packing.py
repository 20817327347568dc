"""How ordered a bed is: the hexagonal bond-orientational order psi6 of a 2D packing of discs.

For each grain j with neighbours k (bond angles theta_jk measured from the x axis),

    psi6_j = (1 / n_j) sum_k exp(6 i theta_jk)

(Nelson & Halperin 1979; Steinhardt, Nelson & Ronchetti 1983 in 3D). A grain in a perfect hexagonal
(triangular) lattice has |psi6_j| = 1; on a square lattice the four bonds cancel, |psi6_j| = 0; in a random
dense packing of discs the mean of |psi6_j| is typically 0.4-0.7, lower the more polydisperse.

Neighbours
    two grains are neighbours when their centres are closer than ``(d_j + d_k) / 2 * (1 + gap)``: in contact, or
    nearly (``gap`` = 0.1 by default: a settled bed's grains overlap slightly or sit a few per cent apart). The
    domain is periodic in x (its ``length``), not in z.
Which grains
    the mobile grains with at least 2 neighbours; the fixed bottom row is a neighbour but not a centre (its
    spacing is set, not settled).

Two numbers summarise a bed:

local order ``psi6_local``
    the mean of |psi6_j|: how hexagonal each grain's surroundings are;
global order ``psi6_global``
    |mean of psi6_j|: whether the bed is one crystal (the same lattice orientation throughout) or many.

>>> import numpy as np
>>> a = 1.0e-3                                   # a triangular lattice of 1 mm discs, 20 x 10, periodic in x
>>> i, j = np.meshgrid(np.arange(20), np.arange(10))
>>> x = (i + 0.5 * (j % 2)) * a; z = j * a * np.sqrt(3) / 2
>>> r = bed_order(x.ravel(), z.ravel(), np.full(200, a), length=20 * a)
>>> round(r["psi6_local"], 12), round(r["psi6_global"], 12)
(1.0, 1.0)
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: Two grains closer than (d_j + d_k) / 2 (1 + NEIGHBOUR_GAP) are neighbours.
NEIGHBOUR_GAP = 0.1


def psi6(x, z, d, length: float, gap: float = NEIGHBOUR_GAP) -> tuple[np.ndarray, np.ndarray]:
    """psi6_j of every grain (complex; NaN where it has fewer than 2 neighbours) and its neighbour count.

    ``x``, ``z`` centres [m], ``d`` diameters [m], ``length`` the periodic domain length in x [m].
    """
    x, z, d = (np.asarray(v, float) for v in (x, z, d))
    n = x.size
    reach = float(d.max()) * (1.0 + gap)
    height = float(z.max() - z.min()) + 2.0 * reach + 1.0
    xw = np.mod(x, length)
    xw = np.where(xw >= length, 0.0, xw)  # a tiny negative x wraps to length itself in floating point
    pts = np.column_stack([xw, z - z.min()])
    tree = cKDTree(pts, boxsize=[length, height])
    pairs = tree.query_pairs(reach, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    dx = x[b] - x[a]
    dx -= length * np.round(dx / length)
    dz = z[b] - z[a]
    near = np.hypot(dx, dz) < 0.5 * (d[a] + d[b]) * (1.0 + gap)
    a, b, dx, dz = a[near], b[near], dx[near], dz[near]
    bond = np.exp(6j * np.arctan2(dz, dx))  # the reverse bond has angle + pi: the same exp(6 i theta)
    total = np.zeros(n, complex)
    count = np.zeros(n, np.int64)
    np.add.at(total, a, bond)
    np.add.at(total, b, bond)
    np.add.at(count, a, 1)
    np.add.at(count, b, 1)
    out = np.full(n, np.nan + 0j)
    ok = count >= 2
    out[ok] = total[ok] / count[ok]
    return out, count


def bed_order(x, z, d, length: float, fixed=None, gap: float = NEIGHBOUR_GAP) -> dict:
    """``psi6_local``, ``psi6_global`` and ``grains`` (the centres counted) of a bed (see the module docstring);
    ``fixed`` (1 for a fixed grain) excludes those grains as centres."""
    p, count = psi6(x, z, d, length, gap)
    centre = np.isfinite(p.real)
    if fixed is not None:
        centre &= np.asarray(fixed) == 0
    sel = p[centre]
    return {"psi6_local": float(np.mean(np.abs(sel))) if sel.size else float("nan"),
            "psi6_global": float(np.abs(np.mean(sel))) if sel.size else float("nan"),
            "grains": int(sel.size), "mean_neighbours": float(count[centre].mean()) if sel.size else float("nan")}
