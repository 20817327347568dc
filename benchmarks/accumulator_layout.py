"""The Eq. 14 slab accumulator in two memory layouts: grain-major Qz[w, k, j] (the engine's) and slab-major Qz[w, j, k].

    python benchmarks/accumulator_layout.py [--tiles 1 16] [--calls 20] [--repeats 7]

A lever measured and not taken (docs/performance.md): the engine's accumulator gives each grain a row of
n_z + 1 slabs (8 kB), so one sample touches one row per grain and window, scattered over W n 8 kB; slab-major,
the grains at one height share a row, and the rows of the bed's few slabs stay in cache. Both functions
below are the accumulator of kernels/loops.py (``accumulate``) written out for one layout each, serial,
with both windows open, on the paper bed tiled ``--tiles`` times with small random velocities; they give the
same numbers (checked and printed). Median seconds per call over ``--repeats`` repeats of ``--calls`` calls.
"""
import argparse, sys, time, statistics
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from threads_ratio import build  # noqa: E402

from saltation import load_scene  # noqa: E402
from saltation.application.bed import bed_for_scene  # noqa: E402
from saltation.kernels.layout import D, ID, VOL, VX, Z  # noqa: E402
from saltation.kernels.slabs import slab_range, slab_volume  # noqa: E402


@numba.njit(error_model="numpy")
def acc_grain_major(G, nm, weight, Qg, Qz, Lx, dz, nz, nw):
    for w in range(nw):
        for i in range(nm):
            k = int(G[ID, i])
            vx = G[VX, i]
            di = G[D, i]
            Qg[w, k] += G[VOL, i] / di * vx * weight / Lx
            zi = G[Z, i]
            r = 0.5 * di
            jlo, jhi = slab_range(zi, r, dz, nz)
            c = vx * weight / (Lx * di * dz)
            for j in range(jlo, jhi + 1):
                Qz[w, k, j] += c * slab_volume(r, (j - 0.5) * dz - zi, (j + 0.5) * dz - zi)


@numba.njit(error_model="numpy")
def acc_slab_major(G, nm, weight, Qg, Qz, Lx, dz, nz, nw):
    for w in range(nw):
        for i in range(nm):
            k = int(G[ID, i])
            vx = G[VX, i]
            di = G[D, i]
            Qg[w, k] += G[VOL, i] / di * vx * weight / Lx
            zi = G[Z, i]
            r = 0.5 * di
            jlo, jhi = slab_range(zi, r, dz, nz)
            c = vx * weight / (Lx * di * dz)
            for j in range(jlo, jhi + 1):
                Qz[w, j, k] += c * slab_volume(r, (j - 0.5) * dz - zi, (j + 0.5) * dz - zi)


p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
p.add_argument("--tiles", type=int, nargs="+", default=[1, 16])
p.add_argument("--calls", type=int, default=20)
p.add_argument("--repeats", type=int, default=7)
a = p.parse_args()
base = load_scene(overrides=["run.progress=false"])
g = bed_for_scene(base, progress=False)
for tiles in a.tiles:
    sim = build(base, g, tiles, "coupled", 1)
    G = sim.G.copy()
    G[VX, :sim.nm] = 1e-3 * np.random.default_rng(1).standard_normal(sim.nm)
    m = sim.module
    sp = sim.sp
    nz = sim.Qz.shape[2] - 1
    nw = 2
    Lx, dz = sp[m.SP_LX], sp[m.SP_DZ]
    QA = np.zeros((nw, sim.nm, nz + 1))
    QB = np.zeros((nw, nz + 1, sim.nm))
    Qg = np.zeros((nw, sim.nm))
    QA += 0.0  # touch every page before timing
    QB += 0.0
    acc_grain_major(G, sim.nm, 1e-5, Qg, QA, Lx, dz, nz, nw)
    acc_slab_major(G, sim.nm, 1e-5, Qg, QB, Lx, dz, nz, nw)
    ra, rb = [], []
    # (the two layouts' Qg is shared: both add the same values to it)
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        for _ in range(a.calls):
            acc_grain_major(G, sim.nm, 1e-5, Qg, QA, Lx, dz, nz, nw)
        t1 = time.perf_counter()
        for _ in range(a.calls):
            acc_slab_major(G, sim.nm, 1e-5, Qg, QB, Lx, dz, nz, nw)
        t2 = time.perf_counter()
        ra.append((t1 - t0) / a.calls)
        rb.append((t2 - t1) / a.calls)
    print(f"{sim.n} grains, nz {nz}, dz {dz*1e6:.0f} um: grain-major {statistics.median(ra)*1e6:.0f} us/call, "
          f"slab-major {statistics.median(rb)*1e6:.0f} us/call; equal: {np.array_equal(QA, QB.transpose(0, 2, 1))}")
