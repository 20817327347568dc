"""The contact loop in blocks against the engine's pair-by-pair loop, on the engine's own state and list.

    python benchmarks/contact_blocks.py [--state transport|static] [--block 128] [--calls 1000] [--repeats 5]

The lever of docs/performance.md, "The contact loop in blocks": the pairs of the half list in blocks of
``--block``; per block the geometry and Table 1's law computed over every pair without a data-dependent branch
(selects, a pair that does not touch gives exactly zero), the law's parameters passed as scalars (so that the
compiler may vectorise), then the forces added to both grains in list order. Written here, not in the engine,
for the default composition (linear spring-dashpot with rotation, no sleeping).

Printed: whether the blocked loop's forces and torques are the engine's bit for bit (``contact_forces`` of the
compiled step of the paper scene, on the same copy of the state), the median time per call of each (one thread,
``--calls`` calls x ``--repeats``), and the packed and scalar square roots, divides and multiplies in the
blocked loop's machine code (as ``vectorisation_probe.py`` counts them). The owner of each listed pair, which
the blocked loop needs and the half list does not store, is made once before the timing (a list build would make
it): its cost is not in the figure.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numba
import numpy as np

from saltation import load_scene

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import engine_copy, law_params, median_call, simulation_at  # noqa: E402
from parts import _own_list  # noqa: E402


@numba.njit(error_model="numpy")
def owners(start, n):
    """The owner i of every pair k of the half list (start[i] <= k < start[i + 1])."""
    out = np.empty(start[n], np.int64)
    for i in range(n):
        for k in range(start[i], start[i + 1]):
            out[k] = i
    return out


@numba.njit(error_model="numpy", inline="always")
def _pair_force(dx, dz, R, dvx, dvz, w, k_n, nu_n, nu_t, mu, clamp, cap0):
    """The engine's ``_pair`` and Table 1's law without a branch on the data: (px, pz, ft) on grain i, exactly zero
    for a pair that does not touch (``dx`` minimum-imaged, ``w`` = (d_i w_i + d_j w_j) / 2)."""
    r2 = dx * dx + dz * dz
    near = r2 < R * R
    r = math.sqrt(r2 if near else R * R)
    touch = near and R - r > 0.0  # the engine's two tests: the distance, then delta > 0 (rounding can split them)
    inv_r = 1.0 / r
    nx = dx * inv_r
    nz = dz * inv_r
    ddelta = -(dvx * nx + dvz * nz)
    vt = -dvx * nz + dvz * nx + w
    fn = k_n * (R - r) + nu_n * ddelta
    fn = max(fn, 0.0) if clamp != 0.0 else fn
    cap = mu * fn if fn > 0.0 else cap0
    ft = min(max(-nu_t * vt, -cap), cap)
    return ((fn * nx - ft * nz) if touch else 0.0), ((fn * nz + ft * nx) if touch else 0.0), (ft if touch else 0.0)


@numba.njit(error_model="numpy", inline="always")
def _image(dx, Lx):
    return dx - Lx if dx > 0.5 * Lx else (dx + Lx if dx < -0.5 * Lx else dx)


@numba.njit(error_model="numpy", inline="always")
def _scatter(own, nbr, lo, m, px, pz, pt, d, fx, fz, tq):
    """The block's forces added to both grains, in list order (the pair loop's order of the sums)."""
    for b in range(m):
        if pt[b] == 0.0 and px[b] == 0.0 and pz[b] == 0.0:
            continue  # apart (or exactly no force): the pair loop adds nothing for it either
        i, j = own[lo + b], nbr[lo + b]
        fx[i] += px[b]
        fz[i] += pz[b]
        fx[j] -= px[b]
        fz[j] -= pz[b]
        tq[i] += 0.5 * d[i] * pt[b]
        tq[j] += 0.5 * d[j] * pt[b]


@numba.njit(error_model="numpy")
def blocked_contacts(x, z, vx, vz, om, d, own, nbr, npairs, Lx, k_n, nu_n, nu_t, mu, clamp, cap0, fx, fz, tq, block):
    """Sec. 2.2 over the half list in blocks: per block the law over its pairs, reading the grains' rows by
    index, then the ordered scatter (see the module docstring)."""
    px, pz, pt = np.empty(block), np.empty(block), np.empty(block)
    for lo in range(0, npairs, block):
        m = min(block, npairs - lo)
        for b in range(m):
            i, j = own[lo + b], nbr[lo + b]
            px[b], pz[b], pt[b] = _pair_force(_image(x[i] - x[j], Lx), z[i] - z[j], 0.5 * (d[i] + d[j]),
                                              vx[i] - vx[j], vz[i] - vz[j], 0.5 * (d[i] * om[i] + d[j] * om[j]),
                                              k_n, nu_n, nu_t, mu, clamp, cap0)
        _scatter(own, nbr, lo, m, px, pz, pt, d, fx, fz, tq)


@numba.njit(error_model="numpy")
def gathered_contacts(x, z, vx, vz, om, d, own, nbr, npairs, Lx, k_n, nu_n, nu_t, mu, clamp, cap0, fx, fz, tq,
                      block):
    """As :func:`blocked_contacts`, in structure-of-arrays form: per block the pairs' differences gathered into
    contiguous arrays first (scalar loads by index), then the law over those arrays (no index in the loop: the
    part a compiler can vectorise), then the ordered scatter."""
    gx, gz, gR = np.empty(block), np.empty(block), np.empty(block)
    gvx, gvz, gw = np.empty(block), np.empty(block), np.empty(block)
    px, pz, pt = np.empty(block), np.empty(block), np.empty(block)
    for lo in range(0, npairs, block):
        m = min(block, npairs - lo)
        for b in range(m):
            i, j = own[lo + b], nbr[lo + b]
            gx[b] = _image(x[i] - x[j], Lx)
            gz[b] = z[i] - z[j]
            gR[b] = 0.5 * (d[i] + d[j])
            gvx[b] = vx[i] - vx[j]
            gvz[b] = vz[i] - vz[j]
            gw[b] = 0.5 * (d[i] * om[i] + d[j] * om[j])
        for b in range(m):
            px[b], pz[b], pt[b] = _pair_force(gx[b], gz[b], gR[b], gvx[b], gvz[b], gw[b], k_n, nu_n, nu_t, mu, clamp,
                                              cap0)
        _scatter(own, nbr, lo, m, px, pz, pt, d, fx, fz, tq)


def packed_counts(fn) -> dict:
    asm = "\n".join(fn.inspect_asm().values())
    out = {}
    for op in ("sqrt", "div", "mul"):
        out[op] = (len(re.findall(rf"\bv?{op}pd\b", asm)), len(re.findall(rf"\bv?{op}sd\b", asm)))
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--state", choices=("transport", "static"), default="transport")
    p.add_argument("--spinup", type=float, default=0.5)
    p.add_argument("--block", type=int, default=128)
    p.add_argument("--calls", type=int, default=1000)
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args(argv)
    numba.set_num_threads(1)
    scene = load_scene(None, [])
    sim = simulation_at(a.state, spinup=a.spinup, scene=scene)
    m = sim.module
    if m.SLEEP or not m.HAS_ROTATION or scene.tree["contact"]["law"] != "linear-spring-dashpot":
        print("this benchmark writes the default composition's loop only (Table 1's law, rotation, no sleeping)")
        return 2
    sp = sim.sp
    cp = law_params(sim)["cp"]
    G = engine_copy(sim)
    n = sim.n
    Lx = sp[m.SP_LX]
    start, nbl, stats = _own_list(sim, G)
    nbr = nbl[0]
    own = owners(start, n)
    npairs = int(start[n])
    rows = {name: G[getattr(m, name)] for name in ("X", "Z", "VX", "VZ", "OM", "D")}
    k_n, nu_n, nu_t, mu, clamp, cap0 = (float(v) for v in cp[:6])

    def engine():
        G[m.FX] = 0.0
        G[m.FZ] = 0.0
        G[m.TQ] = 0.0
        m.contact_forces(G, n, start, nbr, Lx, cp, 1e30, sp[m.SP_DMIN], stats, False)

    fx, fz, tq = (np.zeros(n) for _ in range(3))

    def variant(kernel):
        def call():
            fx[:] = 0.0
            fz[:] = 0.0
            tq[:] = 0.0
            kernel(rows["X"], rows["Z"], rows["VX"], rows["VZ"], rows["OM"], rows["D"], own, nbr, npairs, Lx,
                   k_n, nu_n, nu_t, mu, clamp, cap0, fx, fz, tq, a.block)
        return call

    engine()
    ref = [G[m.FX][:n].copy(), G[m.FZ][:n].copy(), G[m.TQ][:n].copy()]
    dx = rows["X"][own] - rows["X"][nbr[:npairs]]
    dx = np.where(dx > 0.5 * Lx, dx - Lx, np.where(dx < -0.5 * Lx, dx + Lx, dx))
    dz = rows["Z"][own] - rows["Z"][nbr[:npairs]]
    R = 0.5 * (rows["D"][own] + rows["D"][nbr[:npairs]])
    touching = int(np.count_nonzero(dx * dx + dz * dz < R * R))
    print(f"state {a.state} ({a.spinup:g} s in), {n} grains, {npairs} listed pairs of which {touching} touch; one "
          f"thread; blocks of {a.block}")
    t_engine = median_call(engine, a.calls, a.repeats)
    print(f"engine, pair by pair: {t_engine * 1e6:.2f} us per call")
    ok = True
    for name, kernel in (("blocked", blocked_contacts), ("blocked, gathered (structure of arrays)", gathered_contacts)):
        call = variant(kernel)
        call()
        same = all(r.tobytes() == b.tobytes() for r, b in zip(ref, (fx, fz, tq)))  # bits, -0.0 apart from 0.0
        worst = max(float(np.max(np.abs(r - b))) for r, b in zip(ref, (fx, fz, tq)))
        t = median_call(call, a.calls, a.repeats)
        counts = packed_counts(kernel)
        print(f"{name}: {t * 1e6:.2f} us per call (engine / this {t_engine / t:.3f}); forces and torques bit for bit "
              f"the engine's: {same} (largest difference {worst:.3g}); machine code packed / scalar: "
              + ", ".join(f"{op} {pk} / {sc}" for op, (pk, sc) in counts.items()))
        ok = ok and same
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
