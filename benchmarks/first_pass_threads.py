"""The parallel step's first pass at 2 against 1 thread, timed in alternation.

    python benchmarks/first_pass_threads.py [--tiles 16] [--pairs 9] [--calls 100]

The first pass of the fused step (kernels/loops.py ``fused_forces``: the integrator's stages before the
force stage, the list check and the body and fluid forces) is ``fused_forces`` less the contact loop that it
calls; both are timed ``--calls`` times at one thread, then at two, ``--pairs`` times, on the parallel step
of the paper bed tiled ``--tiles`` times (static; no grain moves: dt = 0). Prints the median and the range
of the pairs' ratios for the first pass and for the contact loop, and the chunk size (``CHECK_CHUNK``).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba.typed import List

sys.path.insert(0, str(Path(__file__).resolve().parent))

from threads_ratio import build  # noqa: E402

from saltation import load_scene  # noqa: E402
from saltation.application.bed import bed_for_scene  # noqa: E402


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tiles", type=int, default=16)
    p.add_argument("--pairs", type=int, default=9)
    p.add_argument("--calls", type=int, default=100)
    a = p.parse_args(argv)
    base = load_scene(overrides=["run.progress=false"])
    sim = build(base, bed_for_scene(base, progress=False), a.tiles, "coupled", 2)
    m = sim.module
    sp = sim.sp.copy()
    sp[m.SP_MAXOVERLAP] = 1e30
    G = sim.G.copy()
    stats = np.zeros_like(sim.stats)
    nbl = List()
    nbl.append(sim.nbl[0].copy())
    start = sim.start.copy()
    Lx = sp[m.SP_LX]
    m.build_neighbours(G, sim.n, sim.nm, Lx, sp[m.SP_SKIN], start, nbl, stats, sp[m.SP_HORIZON], sp[m.SP_SORT] != 0.0)

    def timed(th):
        numba.set_num_threads(th)
        sp[m.SP_RANGES] = th
        m.fused_forces(G, sim.n, sim.nm, start, nbl, sim.u, sp, sim.cp, sim.dp, stats, 0.0)
        t0 = time.perf_counter()
        for _ in range(a.calls):
            m.fused_forces(G, sim.n, sim.nm, start, nbl, sim.u, sp, sim.cp, sim.dp, stats, 0.0)
        t1 = time.perf_counter()
        for _ in range(a.calls):
            m.contact_forces(G, sim.n, start, nbl[0], Lx, sim.cp, 1e30, sp[m.SP_DMIN], stats, False, th)
        t2 = time.perf_counter()
        return ((t1 - t0) - (t2 - t1)) / a.calls, (t2 - t1) / a.calls

    first, contacts = [], []
    for _ in range(a.pairs):
        f1, c1 = timed(1)
        f2, c2 = timed(2)
        first.append(f1 / f2)
        contacts.append(c1 / c2)
    print(f"{sim.n} grains, CHECK_CHUNK {m.CHECK_CHUNK}, {a.pairs} pairs of {a.calls} calls: first pass 2 vs 1 thread "
          f"{statistics.median(first):.2f}x ({min(first):.2f}-{max(first):.2f}), contacts "
          f"{statistics.median(contacts):.2f}x ({min(contacts):.2f}-{max(contacts):.2f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
