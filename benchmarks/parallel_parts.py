"""The parallel step part by part: what each part of the fused step costs at 1 and 2 threads.

    python benchmarks/parallel_parts.py [--tiles 16] [--threads 1 2] [--mode coupled|dem] [--calls N] [--bed F]

Builds the parallel step (``run.threads`` = the largest count asked, ``run.parallel_min_grains = 0``) on the
static bed tiled ``--tiles`` times along x (as benchmarks/scaling.py does), and for each thread count
(``numba.set_num_threads``; the contact loop's range count ``sp[SP_RANGES]`` set to the same number, as
the engine sets it) times:

- the whole step (``Simulation.advance``, median of ``--repeats`` repeats of ``--steps`` steps);
- each part of the fused step on copies of the state, median over 5 repeats of ``--calls`` calls:
  the first pass (the integrator's stages before the force stage, the list check and the body and fluid
  forces: ``fused_forces`` less the contact loop timed on its own), the contact loop
  (``contact_forces`` over ``sp[SP_RANGES]`` ranges), the pass after the forces (``after_pass``), the
  coupling and flow solve (``flow_update``, serial, once per ``flow.update_interval`` steps), the Eq. 14
  accumulators (once per ``output.sample_interval`` steps) and the list rebuild (serial; per step at the
  rebuild interval measured over the whole-step timing).

The first column is the serial step (``run.threads = 1``, what the engine runs at one thread), built in the
same process and timed the same way; the speed-ups are against it. It prints each part per step, its speed-up from the first thread count to the others, the part of the
step that stays serial, and the bound that Amdahl's law puts on the step's speed-up from it. The rows
are measured on a static bed, where the list is rarely rebuilt; in transport the rebuild's share grows.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from parts import _median_call  # noqa: E402
from scaling import DEM_ONLY, tiled  # noqa: E402

from saltation import build_simulation, load_scene  # noqa: E402
from saltation.application.bed import bed_for_scene  # noqa: E402
from saltation.bench import _machine, timed_steps  # noqa: E402
from saltation.io.grainfile import read_grain_file  # noqa: E402

SERIAL = ("coupling + flow solve (serial)", "list rebuild (serial)")


def part_times(sim, threads: int, calls: int, rebuild_every: float) -> dict:
    """Seconds per step of each part of the fused step at ``threads`` threads, on copies of the state."""
    m = sim.module
    sp = sim.sp.copy()
    sp[m.SP_RANGES] = threads
    cp, dp, fp, mp = sim.cp, sim.dp, sim.fp, sim.mp
    n, nm = sim.n, sim.nm
    Lx, dt = sp[m.SP_LX], sp[m.SP_DT]
    stats = np.zeros_like(sim.stats)
    start = sim.start.copy()
    from numba.typed import List

    nbl = List()
    nbl.append(sim.nbl[0].copy())
    G = sim.G.copy()
    m.build_neighbours(G, n, nm, Lx, sp[m.SP_SKIN], start, nbl, stats, sp[m.SP_HORIZON], sp[m.SP_SORT] != 0.0)
    u, l = sim.u.copy(), sim.l.copy()
    Fx, Phi, Fd, beta, work = (a.copy() for a in (sim.Fx, sim.Phi, sim.Fd, sim.beta, sim.work))
    Qg, Qz, wtime = sim.Qg.copy(), sim.Qz.copy(), sim.wtime.copy()
    windows = np.array([[0.0, np.inf]] * sim.windows.shape[0])
    every = sp[m.SP_FLOWEVERY]
    sample = sp[m.SP_SAMPLE]
    t = {}
    contacts = _median_call(lambda: m.contact_forces(G, n, start, nbl[0], Lx, cp, 1e30, sp[m.SP_DMIN], stats, False,
                                                     threads), calls)
    G1 = G.copy()
    # the drifts of a static bed move no grain far enough to trigger a rebuild inside these calls
    fused = _median_call(lambda: m.fused_forces(G1, n, nm, start, nbl, u, sp, cp, dp, stats, 0.0), calls)
    t["first pass: drift, list check, body + fluid forces"] = max(fused - contacts, 0.0)
    t["contacts (Sec. 2.2)"] = contacts
    G2 = G.copy()
    t["after pass: floor, kick, drift"] = _median_call(lambda: m.after_pass(G2, nm, cp, 0.0, Lx), calls)
    if m.FLOW_KIND == 2:
        u0, l0 = u.copy(), l.copy()

        def flow():
            u[:] = u0
            l[:] = l0
            m.flow_update(G, n, u, l, Fx, Phi, Fd, beta, work, sp, fp, mp, every * dt, every)

        t[SERIAL[0]] = _median_call(flow, max(10, calls // 10)) / every
    t["accumulators Eq. 14"] = _median_call(lambda: m.accumulate(G, nm, 1.0, 1e-9, windows, wtime, Qg, Qz, sp),
                                            calls) / sample
    rebuild = _median_call(lambda: m.build_neighbours(G, n, nm, Lx, sp[m.SP_SKIN], start, nbl, stats,
                                                      sp[m.SP_HORIZON], sp[m.SP_SORT] != 0.0), max(5, calls // 50))
    t[SERIAL[1]] = rebuild / rebuild_every if rebuild_every > 0 else 0.0
    return t


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tiles", type=int, default=16)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--mode", choices=["coupled", "dem"], default="coupled")
    p.add_argument("--steps", type=int, default=400, help="steps per repeat of the whole step")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--calls", type=int, default=200, help="calls per repeat of each part")
    p.add_argument("--bed", default=None, help="a bed file (default: the paper scene's bed)")
    a = p.parse_args(argv)
    base = load_scene(overrides=["run.progress=false"])
    grains = read_grain_file(Path(a.bed)) if a.bed else bed_for_scene(base, progress=False)
    Lx = base.si["domain.length"]
    overrides = [f"domain.length={a.tiles * Lx} m", f"bed.fixed_count={a.tiles * int(base.si['bed.fixed_count'])}",
                 f"run.threads={max(a.threads)}", "run.parallel_min_grains=0", "run.progress=false", "grains.file="]
    if a.mode == "dem":
        overrides += DEM_ONLY
    sim = build_simulation(load_scene(base.tree, overrides), grains=tiled(grains, a.tiles, Lx), observers=[],
                           progress=False)
    serial = build_simulation(load_scene(base.tree, overrides + ["run.threads=1"]), grains=tiled(grains, a.tiles, Lx),
                              observers=[], progress=False)
    if not sim.coupler.parallel or serial.coupler.parallel:
        raise SystemExit("the scene did not build the parallel and the serial step")
    m = sim.module
    rows = {}
    columns = ["serial"] + list(a.threads)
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
                    "parts": part_times(s, 1 if th == "serial" else th, a.calls, every)}
        sys.stderr.write(f"{th}: {rows[th]['step'] * 1e6:.1f} us/step\n")
    mc = _machine()
    print(f"machine: {mc['cpu']}, {mc['cores']} cores; python {mc['python']}, numpy {mc['numpy']}, "
          f"numba {mc['numba']} ({numba.threading_layer()})")
    print(f"{a.mode}, {sim.n} grains ({a.tiles} tiles), static bed, {sim.start[sim.n]} listed pairs; a list "
          f"rebuild every {rows['serial']['every']:.0f} steps (incl. the forced one per repeat)")
    ref = "serial"
    others = list(a.threads)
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
    serial = sum(rows[ref]["parts"].get(k, 0.0) for k in SERIAL)
    s = serial / sums[ref]
    for th in others:
        bound = 1.0 / (s + (1.0 - s) / th)
        print(f"serial share of the serial step: {s:.1%}; Amdahl's bound at {th} threads: {bound:.2f}x; the parallel "
              f"parts alone: {(sums[ref] - serial) / (sums[th] - sum(rows[th]['parts'].get(k, 0.0) for k in SERIAL)):.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
