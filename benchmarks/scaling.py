"""Cost per grain-step against the size of the scene: 1, 4 and 16 copies of a bed, 1 and 2 threads.

    python benchmarks/scaling.py [--tiles 1 4 16] [--threads 1 2] [--modes dem coupled] [--sort on off]
                                 [--fuse on off] [--steps N] [--repeats R] [--bed FILE] [--json FILE]

Measures: us/step and ns/grain-step of the compiled step, the ratio of each size's ns/grain-step to the
smallest one's, and two threads against one (docs/performance.md quotes the one-thread step at 1,600 and
25,600 grains and its growth with the size, from
``--tiles 1 4 16 --threads 1 2 --steps 4000 --repeats 7``, and the fused step against the stage loops,
from ``--fuse on off``).

Configuration: the bed (default: the paper scene's settled bed, sigma_phi = 0.5, 1500 mobile + 100 fixed
grains over Lx = 2.5 cm; ``--bed`` another, so that two revisions time one bed) tiled along x
(``common.tiled_simulation``: 1,600, 6,400 and 25,600 grains), static. Each size runs DEM only
(``flow.model = none``, ``drag.law = none``) and coupled (the paper scene's wind, Theta = 0.04, with its
initial flow), for each thread count; the time of ``--steps`` compiled steps (divided by the number of
tiles, so every size runs the same grain-steps) is the median over ``--repeats`` (``saltation bench``'s
timing: each repeat from the same state, the list rebuilt first). ``--sort on off`` measures every case
with and without the renumbering of the grains in cell order (``run.sort_grains``) and prints the ratio;
``--fuse on off`` the same for the fused step (``run.fuse_passes``) against the stage loops. The
2-thread rows always run the parallel step (``run.parallel_min_grains = 0``), also where the engine
would choose the serial one.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from common import machine_line, paper_bed, tiled_simulation

from saltation.bench import _machine, timed_steps


def measure(base, grains, k: int, mode: str, threads: int, steps: int, repeats: int, sort: bool = True,
            fuse: bool = True) -> dict:
    sim = tiled_simulation(base, grains, k, mode, threads,
                           [f"run.sort_grains={'true' if sort else 'false'}",
                            f"run.fuse_passes={'true' if fuse else 'false'}"])
    times = timed_steps(sim, steps, repeats, force_rebuild=True)
    med = statistics.median(times)
    return {"tiles": k, "grains": sim.n, "mode": mode, "threads": threads, "sort": sort, "fuse": fuse, "steps": steps,
            "repeats": repeats,
            "us_per_step": med / steps * 1e6, "ns_per_grain_step": med / steps / sim.n * 1e9,
            "min_us": min(times) / steps * 1e6, "max_us": max(times) / steps * 1e6,
            "parallel": bool(sim.coupler.parallel)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tiles", type=int, nargs="+", default=[1, 4, 16])
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--sort", nargs="+", default=["on"], choices=["on", "off"])
    p.add_argument("--fuse", nargs="+", default=["on"], choices=["on", "off"])
    p.add_argument("--modes", nargs="+", default=["dem", "coupled"], choices=["dem", "coupled"])
    p.add_argument("--steps", type=int, default=1000, help="steps per repeat at one tile (fewer for more tiles, "
                                                          "the same number of grain-steps)")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--bed", default=None, help="a bed file (default: the paper scene's bed)")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    base, grains = paper_bed(args.bed)
    rows = []
    t0 = time.perf_counter()
    for mode in args.modes:
        for k in args.tiles:
            for th in args.threads:
                for srt in args.sort:
                    for fu in args.fuse:
                        steps = max(50, args.steps // k)
                        r = measure(base, grains, k, mode, th, steps, args.repeats, srt == "on", fu == "on")
                        rows.append(r)
                        sys.stderr.write(f"{mode} {r['grains']} grains {th} thread(s) sort {srt} fuse {fu}: "
                                         f"{r['ns_per_grain_step']:.1f} ns/grain-step "
                                         f"({time.perf_counter() - t0:.0f} s)\n")
    m = _machine()
    print(machine_line())
    print(f"bed: {args.bed or 'the paper scene (sigma_phi = 0.5)'} tiled {args.tiles}; static; median of "
          f"{args.repeats} repeats")
    print(f"{'mode':>8} {'grains':>7} {'threads':>7} {'sort':>5} {'us/step':>9} {'ns/grain-step':>14} "
          f"{'vs smallest':>12} {'2 vs 1 thread':>14} {'sort on vs off':>15} {'fuse':>5} {'fused vs loops':>15}")
    for r in rows:
        same = [x for x in rows if x["mode"] == r["mode"] and x["sort"] == r["sort"] and x["fuse"] == r["fuse"]]
        ref = next(x for x in same if x["threads"] == r["threads"] and x["tiles"] == min(args.tiles))
        one = next((x for x in same if x["tiles"] == r["tiles"] and x["threads"] == 1), None)
        off = next((x for x in rows if x["mode"] == r["mode"] and x["tiles"] == r["tiles"] and x["threads"] ==
                    r["threads"] and not x["sort"] and x["fuse"] == r["fuse"]), None)
        loops = next((x for x in rows if x["mode"] == r["mode"] and x["tiles"] == r["tiles"] and x["threads"] ==
                      r["threads"] and x["sort"] == r["sort"] and not x["fuse"]), None)
        fgain = f"{loops['us_per_step'] / r['us_per_step']:.2f}x" if loops and r["fuse"] else ""
        speedup = f"{one['us_per_step'] / r['us_per_step']:.2f}x" if one and r["threads"] != 1 else ""
        gain = f"{off['us_per_step'] / r['us_per_step']:.2f}x" if off and r["sort"] else ""
        print(f"{r['mode']:>8} {r['grains']:>7} {r['threads']:>7} {'on' if r['sort'] else 'off':>5} "
              f"{r['us_per_step']:>9.1f} {r['ns_per_grain_step']:>14.1f} "
              f"{r['ns_per_grain_step'] / ref['ns_per_grain_step']:>11.2f}x {speedup:>14} {gain:>15} "
              f"{'on' if r['fuse'] else 'off':>5} {fgain:>15}")
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": m, "args": vars(args), "rows": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
