"""The paper scene's benchmark table, its cheaper compositions, time split, compile time and memory, in one command.

    python benchmarks/run_all.py [--steps 3000] [--repeats 5] [--no-lammps] [--json FILE]

Measures, one thread: for sigma_phi = 0 and 0.5, on the settled bed (static) and 0.3 s into the coupled
run of the paper scene (transport; ``common.simulation_at``), DEM only (no wind, no drag) and coupled
(every term of the paper scene), the median over ``--repeats`` of ``--steps`` compiled steps started from
the same state, as us/step, ns/grain-step and grain-steps/s, and what the wind coupling adds over DEM only.
Then the scene variants that compile a cheaper step (no rotation, no floor, a frozen wind), the time share
of each stage of the coupled step in transport (``parts.py``), the compile time of the paper scene's step
in a fresh process (cold and warm cache, ``saltation.bench.compile_times``), the peak memory of this
process and, when LAMMPS is installed in its own environment, the DEM-only comparison
(``lammps_compare.py``). docs/performance.md quotes ``--steps 3000 --repeats 5``. Printed beside the
figures: the machine, the versions, the time step, the flow update and sample intervals.
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
from pathlib import Path

from common import DEM_ONLY, simulation_at


def state_for(sigma, state, overrides):
    """The simulation of the paper scene at ``sigma`` with ``overrides``, in the coupled run's state."""
    from saltation import load_scene
    from saltation import build_simulation

    base = [f"grains.size.sigma_phi={sigma}"]
    coupled = simulation_at(state, base)
    if not overrides:
        return coupled
    st = coupled.state_arrays()
    st = {k: v for k, v in st.items() if not k.startswith("obs")}
    return build_simulation(load_scene(None, base + overrides), observers=[], progress=False, resume=st)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--no-lammps", action="store_true")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)

    from saltation.bench import _machine, compile_times, timed_steps
    from saltation import load_scene

    info = {"machine": _machine(), "steps": a.steps, "repeats": a.repeats, "rows": []}
    sc = load_scene(None, [])
    info["settings"] = {k: sc.tree["run"][k] for k in ("time_step", "integrator", "skin", "skin_steps")}
    info["settings"].update(flow_update_interval=sc.tree["flow"]["update_interval"],
                            sample_interval=sc.tree["output"]["sample_interval"])
    print(f"machine: {info['machine']}")
    print(f"settings: {info['settings']}; {a.steps} steps x {a.repeats} repeats, median, one thread\n")
    head = f"{'sigma_phi':>9s} {'state':>9s} {'physics':>22s} {'us/step':>9s} {'ns/grain-step':>14s} {'grain-steps/s':>14s}"
    print(head)
    cases = [(s, st, name, ov) for s in (0.0, 0.5) for st in ("static", "transport")
             for name, ov in (("DEM only", DEM_ONLY), ("coupled", []))]
    cases += [(0.5, "transport", "coupled, no rotation", ["grains.rotation=false"]),
              (0.5, "transport", "coupled, no floor", ["contact.floor=false"]),
              (0.5, "transport", "coupled, frozen wind", ["flow.model=frozen"])]
    for sigma, state, name, ov in cases:
        sim = state_for(sigma, state, ov)
        med = statistics.median(timed_steps(sim, a.steps, a.repeats))
        row = {"sigma_phi": sigma, "state": state, "physics": name, "grains": sim.n, "dt": sim.dt,
               "us_per_step": med / a.steps * 1e6, "ns_per_grain_step": med / a.steps / sim.n * 1e9,
               "grain_steps_per_s": a.steps * sim.n / med}
        info["rows"].append(row)
        print(f"{sigma:9.1f} {state:>9s} {name:>22s} {row['us_per_step']:9.1f} {row['ns_per_grain_step']:14.1f} "
              f"{row['grain_steps_per_s']:14.3e}", flush=True)
    by = {(r["sigma_phi"], r["state"], r["physics"]): r["us_per_step"] for r in info["rows"]}
    for sigma in (0.0, 0.5):
        for state in ("static", "transport"):
            extra = by[(sigma, state, "coupled")] / by[(sigma, state, "DEM only")] - 1
            print(f"wind coupling adds {extra:+.0%} over DEM only (sigma_phi = {sigma}, {state})")

    from parts import per_step, stage_times

    sim = state_for(0.5, "transport", [])
    res = stage_times(sim, 1000)
    r0 = int(sim.stats[sim.module.ST_REBUILDS])
    sim.advance(3000)
    every = 3000 / max(int(sim.stats[sim.module.ST_REBUILDS]) - r0, 1)
    steps = per_step(sim, res["times"], every)
    total = sum(steps.values())
    info["parts"] = {k: v * 1e6 for k, v in steps.items()}
    print(f"\ntime share, coupled step, sigma_phi = 0.5 in transport (a list rebuild every {every:.0f} steps):")
    for k, v in steps.items():
        print(f"  {k:42s} {v * 1e6:7.2f} us  {v / total:6.1%}")

    info["compile"] = compile_times((None, []))
    print(f"\ncompile (paper scene, fresh process): cold {info['compile']['cold_build_s']:.1f} s, "
          f"warm {info['compile']['warm_build_s']:.1f} s (numba's disk cache)")
    info["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak memory of this process: {info['peak_rss_mb']:.0f} MB")

    if not a.no_lammps:
        import lammps_compare

        print()
        info["lammps"] = lammps_compare.main(["--steps", str(a.steps), "--repeats", str(a.repeats)])
    if a.json:
        Path(a.json).write_text(json.dumps(info, indent=1, default=float))


if __name__ == "__main__":
    main()
