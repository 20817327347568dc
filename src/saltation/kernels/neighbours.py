"""The Verlet list of the contact search (Sec. 2.1), built from a cell list, and the grains' renumbering in
cell order.

These loops depend on no law and no feature of a scene: they are compiled once (numba's on-disk cache) and
shared by every composed step (:mod:`saltation.kernels.loops` imports them), instead of being compiled again
inside each generated step module. Positions [m], diameters [m], skins [m], the domain length ``Lx`` [m].
"""

import math

import numba
import numpy as np

from saltation.kernels.layout import D, SKN, ST_PAIRS, ST_REBUILDS, VX, VZ, X, XREF, Z, ZREF  # noqa: F401


@numba.njit(cache=True, error_model="numpy", inline="always")
def _minimum_image(dx, Lx):
    """The x separation [m] brought into [-Lx/2, Lx/2] (periodic in x); exact for |dx| < 1.5 Lx, i.e. any
    two positions in [0, Lx) and any displacement shorter than Lx/2."""
    if dx > 0.5 * Lx:
        return dx - Lx
    if dx < -0.5 * Lx:
        return dx + Lx
    return dx


# The per-grain helpers below are inlined into the loops (numba's inline="always"). An inlined helper that takes
# the grain array and branches (several returns, a conditional store) leaves a reference count increment and
# decrement of the array on every grain, which numba's pruning does not remove: each helper that takes G
# reads and writes it in straight-line code, and hands the branching to a helper of scalars
# (docs/architecture.md, Per-grain helpers; benchmarks/instructions.py counts what each loop retires).



@numba.njit(cache=True, error_model="numpy", inline="always")
def _cell_grid(G, n, Lx, skin, min_columns):
    """The cells of the list build: ``(dmax, cut, ncx, cw, zmin, ncz)``. Cells are ``cut = max d + skin``
    high and at least as wide, ``ncx = floor(Lx / cut)`` columns of width ``Lx / ncx`` (one column when
    that is fewer than ``min_columns``), rows from the lowest grain, at most 4096 (higher grains share the
    top row)."""
    d = G[D]
    z = G[Z]
    dmax = 0.0
    zmin = np.inf
    zmax = -np.inf
    for i in range(n):
        if d[i] > dmax:
            dmax = d[i]
        if z[i] < zmin:
            zmin = z[i]
        if z[i] > zmax:
            zmax = z[i]
    cut = dmax + skin
    ncx = int(Lx // cut)
    if ncx < min_columns:
        ncx = 1
    ncz = int((zmax - zmin) // cut) + 1
    if ncz > 4096:
        ncz = 4096
    return dmax, cut, ncx, Lx / ncx, zmin, ncz



@numba.njit(cache=True, error_model="numpy", inline="always")
def _cell_of(xi, zi, cw, cut, ncx, zmin, ncz):
    """The index ``row * ncx + column`` of the cell holding a centre at (xi, zi) (see :func:`_cell_grid`)."""
    cx = int(xi / cw)
    if cx >= ncx:
        cx = ncx - 1
    if cx < 0:
        cx = 0
    cz = int((zi - zmin) / cut)
    if cz >= ncz:
        cz = ncz - 1
    return cz * ncx + cx



@numba.njit(cache=True, error_model="numpy")
def _build_into(G, n, nm, Lx, skin, start, nbr, horizon=0.0):
    """Verlet list from a cell list: pairs closer than (d_i + d_j)/2 + s_i + s_j, in CSR form by owner.

    Each grain's skin is ``s_i = skin/2 + min(|v_i| horizon, max d)`` (row SKN)
    when ``|v_i| horizon >= skin/2``, else ``skin/2``: for a fast grain, the
    distance it covers in ``horizon`` seconds is added, so that a fast grain far from any other does not
    force a rebuild every few steps. Grains with ``s_i = skin/2`` are paired
    through the half stencil below; a grain with a larger skin searches its
    own, wider block of cells for every partner.

    Cells are (max d + skin) wide, visited with a half stencil (the same cell
    after the grain, then the right, upper-left, upper and upper-right cells),
    so every pair is tested once; the pairs found are then sorted by owner
    (``start[i] .. start[i+1]`` index ``nbr``), each pair once, in the serial
    and the parallel step alike. Fixed–fixed pairs are left out. Periodic in x (minimum image), open in z; at most 4096 cell rows
    (higher grains share the top row, which keeps the search exact). Returns
    the number of list entries; when it exceeds ``nbr.size`` nothing is
    written and the caller grows the list.
    """
    x = G[X]
    z = G[Z]
    d = G[D]
    sk = G[SKN]
    s0 = 0.5 * skin
    dmax, cut, ncx, cw, zmin, ncz = _cell_grid(G, n, Lx, skin, 3)
    smax = s0
    nwide = 0
    for i in range(n):
        extra = 0.0
        if i < nm and horizon > 0.0:
            extra = math.sqrt(G[VX, i] * G[VX, i] + G[VZ, i] * G[VZ, i]) * horizon
            if extra < s0:
                extra = 0.0  # the plain skin covers it: keep the grain in the cheap half-stencil search
            elif extra > dmax:
                extra = dmax
        sk[i] = s0 + extra
        if extra > 0.0:
            nwide += 1
            if sk[i] > smax:
                smax = sk[i]
    ncell = ncx * ncz
    count = np.zeros(ncell + 1, np.int64)
    cell = np.empty(n, np.int64)
    for i in range(n):
        c = _cell_of(x[i], z[i], cw, cut, ncx, zmin, ncz)
        cell[i] = c
        count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell[i]
        order[fill[c]] = i
        fill[c] += 1
    # cell-sorted copies: the candidate loops below read contiguous memory
    xs = np.empty(n)
    zs = np.empty(n)
    rs = np.empty(n)
    wide = np.zeros(n, np.bool_)  # by cell position: a grain with a skin above skin/2
    for q in range(n):
        j = order[q]
        xs[q] = x[j]
        zs[q] = z[j]
        rs[q] = 0.5 * d[j]
        wide[q] = sk[j] > s0
    # half stencil: (dx, dz) cell offsets after the own cell; with one column only the row above
    if ncx >= 3:
        sx = np.array([1, -1, 0, 1])
        sz = np.array([0, 1, 1, 1])
    else:
        sx = np.array([0])
        sz = np.array([1])
    cap = nbr.shape[0]
    pi = np.empty(cap + 1, np.int64)
    pj = np.empty(cap + 1, np.int64)
    npair = 0
    for c in range(ncell):
        cz0 = c // ncx
        cx0 = c - cz0 * ncx
        for p in range(count[c], count[c + 1]):
            if wide[p]:
                continue  # paired in the wide search below
            i = order[p]
            xi = xs[p]
            zi = zs[p]
            ri = rs[p] + skin
            fixed_i = i >= nm
            for s in range(-1, sx.shape[0]):
                if s < 0:
                    qlo = p + 1
                    qhi = count[c + 1]
                else:
                    cz = cz0 + sz[s]
                    if cz >= ncz:
                        continue
                    cx = cx0 + sx[s]
                    if cx < 0:
                        cx += ncx
                    elif cx >= ncx:
                        cx -= ncx
                    cc = cz * ncx + cx
                    qlo = count[cc]
                    qhi = count[cc + 1]
                for q in range(qlo, qhi):
                    dx = _minimum_image(xi - xs[q], Lx)
                    dz = zi - zs[q]
                    rc = ri + rs[q]
                    if dx * dx + dz * dz < rc * rc and not wide[q]:
                        j = order[q]
                        if fixed_i and j >= nm:
                            continue
                        if npair < pi.shape[0]:
                            pi[npair] = i
                            pj[npair] = j
                        npair += 1
    if nwide > 0:
        # grains with a wider skin: every partner within contact + s_i + s_j, from a block of cells wide enough
        for p in range(n):
            if not wide[p]:
                continue
            i = order[p]
            xi = xs[p]
            zi = zs[p]
            si = sk[i]
            reach = int(math.ceil((dmax + si + smax) / cut))
            c = cell[i]
            cz0 = c // ncx
            cx0 = c - cz0 * ncx
            ncol = 2 * reach + 1
            if ncol >= ncx:
                ncol = ncx  # every column once
                cxs = 0
            else:
                cxs = cx0 - reach
            for dzc in range(-reach, reach + 1):
                cz = cz0 + dzc
                if cz < 0 or cz >= ncz:
                    continue
                for a in range(ncol):
                    cx = cxs + a
                    if cx < 0:
                        cx += ncx
                    elif cx >= ncx:
                        cx -= ncx
                    cc = cz * ncx + cx
                    for q in range(count[cc], count[cc + 1]):
                        if q == p or (wide[q] and q < p):
                            continue  # itself, or a wide pair found from the other grain
                        j = order[q]
                        dx = _minimum_image(xi - xs[q], Lx)
                        dz = zi - zs[q]
                        rc = rs[p] + rs[q] + si + sk[j]
                        if dx * dx + dz * dz < rc * rc:
                            if npair < pi.shape[0]:
                                pi[npair] = i
                                pj[npair] = j
                            npair += 1
    if npair > cap:
        return npair
    # sort the pairs by owner (counting sort)
    for i in range(n + 1):
        start[i] = 0
    for m in range(npair):
        start[pi[m] + 1] += 1
    for i in range(n):
        start[i + 1] += start[i]
    k = start[n]
    nxt = start[:n].copy()
    for m in range(npair):
        a = pi[m]
        nbr[nxt[a]] = pj[m]
        nxt[a] += 1
    return k



@numba.njit(cache=True, error_model="numpy")
def sort_by_cell(G, n, nm, Lx, skin):
    """Renumber the grains in the order of the cells of the list build: the mobile grains among
    themselves (``0 .. nm-1``), the fixed ones among themselves (``nm .. n-1``), each stably by cell
    (rows of cells from the lowest, each row periodic in x). Every row of ``G`` moves with its grain;
    row ID keeps each column's index in the user's order. Grains that touch then sit close in
    memory, and the contact loop reads the arrays nearly in order. Returns True when the order changed
    (the Verlet list must then be rebuilt before it is used)."""
    x = G[X]
    z = G[Z]
    dmax, cut, ncx, cw, zmin, ncz = _cell_grid(G, n, Lx, skin, 1)
    ncell = ncx * ncz
    cell = np.empty(n, np.int64)
    for i in range(n):
        cell[i] = _cell_of(x[i], z[i], cw, cut, ncx, zmin, ncz)
    order = np.empty(n, np.int64)
    count = np.empty(ncell + 1, np.int64)
    changed = False
    for part in range(2):
        lo = 0 if part == 0 else nm
        hi = nm if part == 0 else n
        if hi - lo < 2:
            for i in range(lo, hi):
                order[i] = i
            continue
        sorted_already = True
        for i in range(lo + 1, hi):
            if cell[i] < cell[i - 1]:
                sorted_already = False
                break
        if sorted_already:
            for i in range(lo, hi):
                order[i] = i
            continue
        changed = True
        count[:] = 0
        for i in range(lo, hi):
            count[cell[i] + 1] += 1
        for c in range(ncell):
            count[c + 1] += count[c]
        for i in range(lo, hi):
            c = cell[i]
            order[lo + count[c]] = i
            count[c] += 1
    if not changed:
        return False
    tmp = np.empty(n)
    for r in range(G.shape[0]):
        for i in range(n):
            tmp[i] = G[r, order[i]]
        for i in range(n):
            G[r, i] = tmp[i]
    return True



@numba.njit(cache=True, error_model="numpy")
def build_neighbours(G, n, nm, Lx, skin, start, nbl, stats, horizon=0.0, sort=False):
    """Rebuild the Verlet list ``nbl[0]`` (a one-array typed list, grown here when full), the grains
    renumbered in cell order first with ``sort`` (:func:`sort_by_cell`)."""
    if sort:
        sort_by_cell(G, n, nm, Lx, skin)
    while True:
        k = _build_into(G, n, nm, Lx, skin, start, nbl[0], horizon)
        if k <= nbl[0].shape[0]:
            break
        nbl[0] = np.empty(k + k // 2 + 64, np.int64)
    for i in range(n):
        G[XREF, i] = G[X, i]
        G[ZREF, i] = G[Z, i]
    stats[ST_REBUILDS] += 1
    stats[ST_PAIRS] = k
    return k

