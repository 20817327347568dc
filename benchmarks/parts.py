"""Where the time of one step goes: each part of the compiled step timed on its own, on one state.

    python benchmarks/parts.py [--state static|transport] [--set KEY=VALUE ...] [--calls N]     # the stages
    python benchmarks/parts.py --fused [--state ...] [--set ...] [--steps N] [--repeats R]        # fused, 1 thread
    python benchmarks/parts.py --threads 1 2 [--tiles 16] [--mode coupled|dem] [--steps N] [--repeats R]
                               [--calls N] [--bed FILE]                                           # by threads
    python benchmarks/parts.py --accumulator-layout [--tiles 1 16] [--calls N] [--repeats R]       # Eq. 14 layout

**The stages** (default; docs/performance.md quotes ``--state transport``, and docs/accuracy.md the list
rebuild interval of ``--state transport --set run.skin_steps=N``). The paper scene (``--set`` overrides it),
one thread, static or 0.3 s into the coupled run (``--spinup``; ``common.simulation_at``). Each stage of the
step (list check, list rebuild, body and fluid forces, contacts, floor, coupling Eq. 9-12 + flow solve +
mixing length, Eq. 14 accumulators, kicks and drifts) is called ``--calls`` times (default 2000) on a copy
of the same state; printed: its median time per call over 5 repeats, per step at the scene's intervals
(the flow every ``flow.update_interval`` steps, the accumulators every ``output.sample_interval``, the list
rebuild at the interval measured over 2000 steps from the state, or ``--rebuild-every``) and its share.

**The fused step, one thread** (``--fused``): the parts of the fused step (``run.fuse_passes``, what the
engine runs) on the same kind of state, each timed on copies as below ("by threads"), beside the whole step
(``Simulation.advance``, median of ``--repeats`` (5) repeats of ``--steps`` (400) steps from the state): the
table of where the time goes. With ``--set run.sleep.enabled=true`` the state is that of a run with sleeping
grains (``--spinup`` seconds in, the share of the mobile grains awake printed), so the parts are those of the
step over a partly sleeping bed. docs/performance.md quotes ``--fused --state transport --spinup 0.5`` with and
without ``--set run.sleep.enabled=true``.

**By threads** (``--threads``). The fused step (``run.fuse_passes``) part by part, on the paper bed tiled
``--tiles`` times (default 16: 25,600 grains; ``common.tiled_simulation``), static, coupled or DEM only.
One process builds the serial step (``run.threads = 1``, what the engine runs at one thread) and the
parallel step (``run.threads`` = the largest count asked, ``run.parallel_min_grains = 0``); for the serial
step and each thread count of the parallel one (``numba.set_num_threads``, the contact loop's range count
``sp[SP_RANGES]`` set alike) it times the whole step (``Simulation.advance``, median of ``--repeats`` (5)
repeats of ``--steps`` (400) steps) and each part on copies of the state, median over 5 repeats of
``--calls`` (default 200) calls: the first pass (the stages before the force stage, the list check and the
body and fluid forces: ``fused_forces`` less the contact loop timed on its own), the contact loop, the pass
after the forces (``after_pass``), the coupling and flow solve (serial; once per ``flow.update_interval``
steps), the Eq. 14 accumulators and the list rebuild (serial; at the rebuild interval of the whole-step
timing). Printed: each part per step, its speed-up over the serial step, the serial share and the bound it
puts on the speed-up (Amdahl). docs/performance.md quotes ``--threads 1 2 --tiles 16 --steps 200
--repeats 5 --calls 100``.

**Accumulator layout** (``--accumulator-layout``): a lever measured and not taken. The engine's Eq. 14
slab accumulator ``Qz[w, grain, slab]`` (grain-major: one row of n_z + 1 slabs, 8 kB, per grain) against
slab-major ``Qz[w, slab, grain]`` (the grains at one height in one row). Both are the engine's own
``accumulate`` (the serial step's), called on a C-ordered grain-major array and on the transposed view of a
C-ordered slab-major one, both windows open, on the paper bed tiled ``--tiles`` times (default 1 and 16)
with small random velocities, the two timed in alternation; printed: median seconds per call over
``--repeats`` (7) repeats of ``--calls`` (20) calls, and whether the two layouts give the same numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np
from common import engine_copy, law_params, machine_line, median_call, paper_bed, simulation_at, tiled_simulation
from numba.typed import List

from saltation.bench import timed_steps

#: the parts of the fused step that run serially whatever the thread count
SERIAL = ("coupling + flow solve (serial)", "list rebuild (serial)")


def _own_list(sim, G, sort=False):
    """A neighbour list of its own for the copy ``G`` (the simulation's start/nbl pair stays consistent)."""
    m = sim.module
    sp = sim.sp
    stats = np.zeros_like(sim.stats)
    start = sim.start.copy()
    nbl = List()
    nbl.append(sim.nbl[0].copy())
    m.build_neighbours(G, sim.n, sim.nm, sp[m.SP_LX], sp[m.SP_SKIN], start, nbl, stats, sp[m.SP_HORIZON], sort)
    return start, nbl, stats


# -- the stages ------------------------------------------------------------------------------------------


def stage_times(sim, calls: int = 2000) -> dict:
    """Median seconds per call of each compiled stage, on copies of the simulation's state."""
    m = sim.module
    G = engine_copy(sim)
    sp = sim.sp
    cp, dp, fp, mp = (law_params(sim)[k] for k in ("cp", "dp", "fp", "mp"))
    n, nm = sim.n, sim.nm
    Lx = sp[m.SP_LX]
    start, nbl, stats = _own_list(sim, G)
    u, l = sim.u.copy(), sim.l.copy()
    Fx, Phi, Fd, beta, work = (a.copy() for a in (sim.Fx, sim.Phi, sim.Fd, sim.beta, sim.work))
    Qg, Qz, wtime = sim.Qg.copy(), sim.Qz.copy(), sim.wtime.copy()
    windows = np.array([[0.0, np.inf]] * sim.windows.shape[0])
    nz = int(sp[m.SP_NZ])
    t = {}
    t["list check"] = median_call(lambda: m.needs_rebuild(G, nm, Lx, 0.5 * sp[m.SP_SKIN], 1e30, stats), calls)
    t["list rebuild"] = median_call(lambda: m.build_neighbours(G, n, nm, Lx, sp[m.SP_SKIN], start, nbl, stats,
                                                               sp[m.SP_HORIZON]), max(10, calls // 20))
    t["body + fluid forces (Eq. 1, 3-5)"] = median_call(
        lambda: m.body_and_fluid_forces(G, n, nm, sp[m.SP_G], u, sp[m.SP_DZ], nz, sp[m.SP_ZTOP], dp), calls)
    t["contacts (Sec. 2.2)"] = median_call(
        lambda: m.contact_forces(G, n, start, nbl[0], Lx, cp, 1e30, sp[m.SP_DMIN], stats, False), calls)
    if m.HAS_FLOOR:
        t["floor"] = median_call(lambda: m.floor_forces(G, nm, cp), calls)
    if m.FLOW_KIND == 2:
        u0, l0 = u.copy(), l.copy()

        def flow():
            u[:] = u0
            l[:] = l0
            m.flow_update(G, n, u, l, Fx, Phi, Fd, beta, work, sp, fp, mp, sp[m.SP_DT], 1.0)

        t["coupling Eq. 9-12 + flow solve + Eq. 8"] = median_call(flow, calls)
    t["accumulators Eq. 14"] = median_call(lambda: m.accumulate(G, nm, 1.0, 1e-9, windows, wtime, Qg, Qz, sp),
                                           calls)
    G2 = G.copy()
    t["kicks + drifts"] = median_call(lambda: (m.kick(G2, nm, 0.0), m.drift(G2, nm, 0.0, Lx),
                                               m.kick(G2, nm, 0.0)), calls)
    return {"times": t, "pairs": int(start[n]), "n": n}


def per_step(sim, parts: dict, rebuild_every: float) -> dict:
    """Seconds per step of each part at the scene's intervals and a given mean list-rebuild interval."""
    every = sim.sp[sim.module.SP_FLOWEVERY]
    sample = sim.sp[sim.module.SP_SAMPLE]
    out = {}
    for k, v in parts.items():
        if k.startswith("coupling"):
            v = v / every
        elif k.startswith("accumulators"):
            v = v / sample
        elif k == "list rebuild":
            v = v / rebuild_every if rebuild_every > 0 else 0.0
        out[k] = v
    return out


def stages(a) -> None:
    sim = simulation_at(a.state, a.overrides, a.spinup)
    res = stage_times(sim, a.calls or 2000)
    if a.rebuild_every is None:
        r0 = int(sim.stats[sim.module.ST_REBUILDS])
        sim.advance(2000)
        nreb = int(sim.stats[sim.module.ST_REBUILDS]) - r0
        a.rebuild_every = 2000 / max(nreb, 1)
    steps = per_step(sim, res["times"], a.rebuild_every)
    total = sum(steps.values())
    print(f"state {a.state}, {res['n']} grains, {res['pairs']} listed pairs, a list rebuild every "
          f"{a.rebuild_every:.1f} steps, overrides {a.overrides}")
    print(f"{'part':42s} {'us/call':>9s} {'us/step':>9s} {'share':>6s}")
    for k, v in res["times"].items():
        print(f"{k:42s} {v * 1e6:9.2f} {steps[k] * 1e6:9.2f} {steps[k] / total:6.1%}")
    print(f"{'sum':42s} {'':9s} {total * 1e6:9.2f}")


def fused_stages(a) -> None:
    sim = simulation_at(a.state, a.overrides, a.spinup)
    calls = a.calls or 2000
    parts = fused_part_times(sim, 1, calls, 1.0)  # the list rebuild per call here; scaled below
    awake = sim.awake_fraction()
    r0 = int(sim.stats[sim.module.ST_REBUILDS])
    saved = sim.state.checkpoint()
    sim.advance(2000)
    every = a.rebuild_every or 2000 / max(int(sim.stats[sim.module.ST_REBUILDS]) - r0, 1)
    sim.state.restore(saved)
    parts[SERIAL[1]] /= every
    whole = statistics.median(timed_steps(sim, a.steps, a.repeats or 5))
    total = sum(parts.values())
    print(f"fused step, one thread; state {a.state} ({a.spinup:g} s in), {sim.n} grains, {sim.start[sim.n]} listed "
          f"pairs, {awake:.0%} of the mobile grains awake, a list rebuild every {every:.1f} steps, overrides "
          f"{a.overrides}")
    print(f"{'part (per step)':52s} {'us/step':>9s} {'share':>6s}")
    for k, v in parts.items():
        print(f"{k:52s} {v * 1e6:9.2f} {v / total:6.1%}")
    print(f"{'sum of the parts':52s} {total * 1e6:9.2f}")
    print(f"{'whole step (Simulation.advance)':52s} {whole / a.steps * 1e6:9.2f}")


# -- by threads ------------------------------------------------------------------------------------------


def fused_part_times(sim, threads: int, calls: int, rebuild_every: float) -> dict:
    """Seconds per step of each part of the fused step at ``threads`` threads, on copies of the state."""
    m = sim.module
    sp = sim.sp.copy()
    sp[m.SP_RANGES] = threads
    cp, dp, fp, mp = (law_params(sim)[k] for k in ("cp", "dp", "fp", "mp"))
    n, nm = sim.n, sim.nm
    Lx, dt = sp[m.SP_LX], sp[m.SP_DT]
    G = engine_copy(sim)
    start, nbl, stats = _own_list(sim, G, sp[m.SP_SORT] != 0.0)
    u, l = sim.u.copy(), sim.l.copy()
    Fx, Phi, Fd, beta, work = (a.copy() for a in (sim.Fx, sim.Phi, sim.Fd, sim.beta, sim.work))
    Qg, Qz, wtime = sim.Qg.copy(), sim.Qz.copy(), sim.wtime.copy()
    windows = np.array([[0.0, np.inf]] * sim.windows.shape[0])
    every = sp[m.SP_FLOWEVERY]
    sample = sp[m.SP_SAMPLE]
    t = {}
    contacts = median_call(lambda: m.contact_forces(G, n, start, nbl[0], Lx, cp, 1e30, sp[m.SP_DMIN], stats, False,
                                                    threads), calls)
    G1 = G.copy()
    # the drifts of a static bed move no grain far enough to trigger a rebuild inside these calls
    fused = median_call(lambda: m.fused_forces(G1, n, nm, start, nbl, u, sp, cp, dp, stats, 0.0), calls)
    t["first pass: drift, list check, body + fluid forces"] = max(fused - contacts, 0.0)
    t["contacts (Sec. 2.2)"] = contacts
    G2 = G.copy()
    t["after pass: floor, kick, drift"] = median_call(lambda: m.after_pass(G2, nm, cp, 0.0, Lx, sp, u, dp), calls)
    if m.FLOW_KIND == 2:
        u0, l0 = u.copy(), l.copy()

        def flow():
            u[:] = u0
            l[:] = l0
            m.flow_update(G, n, u, l, Fx, Phi, Fd, beta, work, sp, fp, mp, every * dt, every)

        t[SERIAL[0]] = median_call(flow, max(10, calls // 10)) / every
    t["accumulators Eq. 14"] = median_call(lambda: m.accumulate(G, nm, 1.0, 1e-9, windows, wtime, Qg, Qz, sp),
                                           calls) / sample
    rebuild = median_call(lambda: m.build_neighbours(G, n, nm, Lx, sp[m.SP_SKIN], start, nbl, stats,
                                                     sp[m.SP_HORIZON], sp[m.SP_SORT] != 0.0), max(5, calls // 50))
    t[SERIAL[1]] = rebuild / rebuild_every if rebuild_every > 0 else 0.0
    return t


def by_threads(a) -> None:
    calls = a.calls or 200
    base, grains = paper_bed(a.bed)
    sim = tiled_simulation(base, grains, a.tiles, a.mode, max(a.threads))
    serial = tiled_simulation(base, grains, a.tiles, a.mode, 1)
    if not sim.coupler.parallel or serial.coupler.parallel:
        raise SystemExit("the scene did not build the parallel and the serial step")
    m = sim.module
    rows = {}
    columns = ["serial", *a.threads]
    for th in columns:
        if th == "serial":
            s = serial
        else:
            s = sim
            numba.set_num_threads(th)
            sim.sp[m.SP_RANGES] = th
        r0 = int(s.stats[m.ST_REBUILDS])
        times = timed_steps(s, a.steps, a.repeats, force_rebuild=True)
        # rebuilds per step over the timed repeats (each repeat starts with one forced rebuild)
        nreb = (int(s.stats[m.ST_REBUILDS]) - r0) / (a.repeats + 1)
        every = a.steps / max(nreb, 1.0)
        rows[th] = {"step": statistics.median(times) / a.steps, "every": every,
                    "parts": fused_part_times(s, 1 if th == "serial" else th, calls, every)}
        print(f"{th}: {rows[th]['step'] * 1e6:.1f} us/step", flush=True)
    print(f"threading layer {numba.threading_layer()}; {a.mode}, {sim.n} grains ({a.tiles} tiles), static bed, "
          f"{sim.start[sim.n]} listed pairs; a list rebuild every {rows['serial']['every']:.0f} steps (incl. the "
          "forced one per repeat)")
    ref, others = "serial", list(a.threads)
    head = "".join(f" {(f'{th} thr [us]' if th != ref else 'serial [us]'):>12s}" for th in columns)
    gain = "".join(f" {f'{th} vs s':>8s}" for th in others)
    print(f"{'part (per step)':52s}{head}{gain}")
    for k in rows[ref]["parts"]:
        vals = "".join(f" {rows[th]['parts'][k] * 1e6:12.2f}" for th in columns)
        gains = "".join(f" {rows[ref]['parts'][k] / max(rows[th]['parts'][k], 1e-12):7.2f}x" for th in others)
        print(f"{k:52s}{vals}{gains}")
    sums = {th: sum(rows[th]["parts"].values()) for th in columns}
    print(f"{'sum of the parts':52s}" + "".join(f" {sums[th] * 1e6:12.2f}" for th in columns)
          + "".join(f" {sums[ref] / sums[th]:7.2f}x" for th in others))
    print(f"{'whole step (Simulation.advance)':52s}" + "".join(f" {rows[th]['step'] * 1e6:12.2f}" for th in columns)
          + "".join(f" {rows[ref]['step'] / rows[th]['step']:7.2f}x" for th in others))
    ser = sum(rows[ref]["parts"].get(k, 0.0) for k in SERIAL)
    s = ser / sums[ref]
    for th in others:
        bound = 1.0 / (s + (1.0 - s) / th)
        rest = sums[th] - sum(rows[th]["parts"].get(k, 0.0) for k in SERIAL)
        print(f"serial share of the serial step: {s:.1%}; Amdahl's bound at {th} threads: {bound:.2f}x; the parallel "
              f"parts alone: {(sums[ref] - ser) / rest:.2f}x")


# -- accumulator layout ----------------------------------------------------------------------------------


def accumulator_layout(a) -> None:
    from saltation.kernels.layout import VX

    calls = a.calls or 20
    base, g = paper_bed(a.bed)
    for k in a.tiles or [1, 16]:
        sim = tiled_simulation(base, g, k, "coupled", 1)
        G = engine_copy(sim)
        G[VX, :sim.nm] = 1e-3 * np.random.default_rng(1).standard_normal(sim.nm)
        m, sp = sim.module, sim.sp
        nz = sim.Qz.shape[2] - 1
        nw = 2
        QA = np.zeros((nw, sim.nm, nz + 1))
        QB = np.zeros((nw, nz + 1, sim.nm))
        Qg = np.zeros((nw, sim.nm))  # shared: both layouts add the same values to it
        QA += 0.0  # touch every page before timing
        QB += 0.0
        windows = np.array([[0.0, np.inf]] * nw)
        wtime = np.zeros(nw)
        QBv = QB.transpose(0, 2, 1)  # indexed [w, grain, slab], stored slab-major

        def acc(Q):
            m.accumulate(G, sim.nm, 1.0, 1e-5, windows, wtime, Qg, Q, sp)

        acc(QA)
        acc(QBv)
        ta, tb = [], []
        for _ in range(a.repeats):  # the two layouts in alternation, repeat by repeat
            t0 = time.perf_counter()
            for _ in range(calls):
                acc(QA)
            t1 = time.perf_counter()
            for _ in range(calls):
                acc(QBv)
            t2 = time.perf_counter()
            ta.append((t1 - t0) / calls)
            tb.append((t2 - t1) / calls)
        ra, rb = statistics.median(ta), statistics.median(tb)
        equal = np.array_equal(QA, QBv)
        print(f"{sim.n} grains, nz {nz}, dz {sp[m.SP_DZ] * 1e6:.0f} um: grain-major {ra * 1e6:.0f} us/call, "
              f"slab-major {rb * 1e6:.0f} us/call; equal: {equal}")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--state", choices=["static", "transport"], default="static", help="the stages: the state")
    p.add_argument("--set", dest="overrides", action="append", default=[], help="the stages: a scene override")
    p.add_argument("--spinup", type=float, default=0.3, help="simulated seconds before a transport state")
    p.add_argument("--calls", type=int, default=None, help="calls per repeat of each part (2000; 200; 20)")
    p.add_argument("--rebuild-every", type=float, default=None,
                   help="mean steps between list rebuilds (default: measured over 2000 steps from the state)")
    p.add_argument("--threads", type=int, nargs="+", default=None, help="the fused step's parts at these counts")
    p.add_argument("--accumulator-layout", action="store_true", help="the Eq. 14 accumulator in two layouts")
    p.add_argument("--tiles", type=int, nargs="+", default=None, help="copies of the bed (16; 1 16)")
    p.add_argument("--mode", choices=["coupled", "dem"], default="coupled")
    p.add_argument("--steps", type=int, default=400, help="by threads: steps per repeat of the whole step")
    p.add_argument("--repeats", type=int, default=None, help="repeats of the whole step (5) or of the calls (7)")
    p.add_argument("--bed", default=None, help="a bed file (default: the paper scene's bed)")
    p.add_argument("--fused", action="store_true", help="the fused step's parts on one thread, and the whole step")
    a = p.parse_args(argv)
    print(machine_line())
    if a.accumulator_layout:
        a.repeats = a.repeats or 7
        accumulator_layout(a)
    elif a.fused:
        fused_stages(a)
    elif a.threads:
        a.repeats = a.repeats or 5
        a.tiles = (a.tiles or [16])[0]
        by_threads(a)
    else:
        stages(a)


if __name__ == "__main__":
    main()
