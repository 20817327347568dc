"""The Eq. 14 slab accumulator in two memory layouts: grain-major Qz[w, k, j] (the engine's) and slab-major Qz[w, j, k].

    python benchmarks/accumulator_layout.py [--tiles 1 16] [--calls 20] [--repeats 7]

A lever measured and not taken (docs/performance.md): the engine's accumulator gives each grain a row of
n_z + 1 slabs (8 kB), so one sample touches one row per grain and window, scattered over W n 8 kB; slab-major,
the grains at one height share a row, and the rows of the bed's few slabs stay in cache. Both are the
engine's own accumulator (kernels/loops.py ``accumulate``, the serial step's), called on a C-ordered
``Qz[w, grain, slab]`` and on the transposed view of a C-ordered ``Qz[w, slab, grain]`` (numba compiles it
for that strided layout), with both windows open, on the paper bed tiled ``--tiles`` times with small random velocities; they give the
same numbers (checked and printed). Median seconds per call over ``--repeats`` repeats of ``--calls`` calls.
"""
import argparse, sys, time, statistics
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from threads_ratio import build  # noqa: E402

from saltation import load_scene  # noqa: E402
from saltation.application.bed import bed_for_scene  # noqa: E402
from saltation.kernels.layout import VX  # noqa: E402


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
    dz = sp[m.SP_DZ]
    QA = np.zeros((nw, sim.nm, nz + 1))
    QB = np.zeros((nw, nz + 1, sim.nm))
    Qg = np.zeros((nw, sim.nm))
    QA += 0.0  # touch every page before timing
    QB += 0.0
    windows = np.array([[0.0, np.inf]] * nw)
    wtime = np.zeros(nw)
    QBv = QB.transpose(0, 2, 1)  # indexed [w, grain, slab], stored slab-major

    def acc(Q):
        m.accumulate(G, sim.nm, 1.0, 1e-5, windows, wtime, Qg, Q, sp)

    acc(QA)
    acc(QBv)
    ra, rb = [], []
    # (the two layouts' Qg is shared: both add the same values to it)
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        for _ in range(a.calls):
            acc(QA)
        t1 = time.perf_counter()
        for _ in range(a.calls):
            acc(QBv)
        t2 = time.perf_counter()
        ra.append((t1 - t0) / a.calls)
        rb.append((t2 - t1) / a.calls)
    print(f"{sim.n} grains, nz {nz}, dz {dz*1e6:.0f} um: grain-major {statistics.median(ra)*1e6:.0f} us/call, "
          f"slab-major {statistics.median(rb)*1e6:.0f} us/call; equal: {np.array_equal(QA, QBv)}")
