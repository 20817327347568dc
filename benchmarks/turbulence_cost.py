"""The cost of the turbulence model (flow.turbulence = "langevin"): the paper scene with and without it, alternating.

    python benchmarks/turbulence_cost.py [--rounds 3] [--steps 2000] [--repeats 5] [--states static transport]
                                         [--set KEY=VALUE ...]

Measures the step with the model against the step without it (docs/performance.md quotes
``--rounds 5 --steps 2000 --repeats 5``), and how many grains the model updates (those above the bed
surface: its cost scales with them).

Configuration: the paper scene, one thread (``--set`` overrides it). For each of ``--rounds`` rounds and
each state (``static``: the settled bed under its initial wind, what ``saltation bench`` times;
``transport``: 0.3 s into the coupled run, grains in flight; ``common.simulation_at``), the scene is timed
without and then with the model (``saltation bench``'s timing: ``--steps`` compiled steps from the same
state, median of ``--repeats``), so that a change in the machine's load hits both alike. Both start from
the same state: the transport state is the one without the model, the model's rows starting at zero (its
first update draws for every grain above the bed, as every later one does). Printed: per state the median
over the rounds of the medians [us/step], their spread and the ratio with/without.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np

from common import simulation_at
from saltation import build_simulation, load_scene
from saltation.bench import timed_steps


def with_model(sim_off, overrides):
    """A Simulation of the scene with the model, in the state of ``sim_off`` (its rows zero)."""
    scene = load_scene(None, list(overrides) + ["flow.turbulence=langevin"])
    st = sim_off.state_arrays()
    G = st["G"]
    extra = build_simulation(scene, grains=sim_off.grains(), observers=[], progress=False, prepare_flow=False)
    full = np.zeros_like(extra.G)
    full[: G.shape[0]] = G
    st["G"] = full
    extra.restore(st)
    return extra


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--states", nargs="+", default=["static", "transport"])
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    args = p.parse_args(argv)
    overrides = ["run.threads=1"] + args.overrides
    sims = {}
    for state in args.states:
        off = simulation_at(state, overrides)
        sims[state] = (off, with_model(off, overrides))
    times = {(s, v): [] for s in args.states for v in ("none", "langevin")}
    for r in range(args.rounds):
        for state, (off, on) in sims.items():
            for variant, sim in (("none", off), ("langevin", on)):
                med = statistics.median(timed_steps(sim, args.steps, args.repeats, force_rebuild=True))
                times[(state, variant)].append(med / args.steps * 1e6)
                print(f"round {r + 1} {state:9s} {variant:8s} {times[(state, variant)][-1]:7.1f} us/step", flush=True)
    print(f"\n{'state':9s} {'none [us/step]':>20s} {'langevin [us/step]':>22s} {'ratio':>6s} {'updated grains':>15s}")
    for state, (off, on) in sims.items():
        a, b = times[(state, "none")], times[(state, "langevin")]
        m = on.module
        active = int(np.count_nonzero(on.G[m.TURBULENCE_W, :on.nm] != 0.0))
        print(f"{state:9s} {statistics.median(a):7.1f} ({min(a):.1f}-{max(a):.1f}) "
              f"{statistics.median(b):9.1f} ({min(b):.1f}-{max(b):.1f}) "
              f"{statistics.median(b) / statistics.median(a):6.3f} {active:>8d} of {on.nm}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
