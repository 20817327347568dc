"""What one composition's compile costs, per entry point of its compiled step (docs/testing.md).

    python benchmarks/compile_times.py [--repeats 3] [-- --set KEY=VALUE ...]

Each repeat is a fresh process with an empty ``$SALTATION_CACHE`` (so nothing comes from numba's disk cache) that
builds the paper scene's simulation (or the scene the ``--set`` options make) and runs it for 0.2 ms, which
compiles every entry point of ``kernels/codegen.py: ENTRY_POINTS`` the run calls, and the neighbour list. To
compare two trees whose bed keys differ, give both the same bed (``-- --set grains.file=BED.nc``), so that
neither settles one (with its own composition) first.
Reported per entry point: the median over the repeats of numba's own timers of its compile (``compiler_lock``,
the whole compile of that entry, with the callees it is the first to need; ``llvm_lock``, the part of it in LLVM),
and the wall time of the build and of the first run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile

from common import machine_line

CHILD = """
import json, sys, time
t0 = time.perf_counter()
from saltation import build_simulation, load_scene
from saltation.kernels import codegen
order, sets = sys.argv[1], sys.argv[2:]
sc = load_scene(None, ["run.duration=0.2 ms", "output.checkpoint_interval=0 s", "run.progress=false", *sets])
t1 = time.perf_counter()
if order == "warm-up":  # the entry points in warm_up's order (run_chunk first), as `Coupler.compile` does
    from saltation.application.compose import coupler_for
    coupler_for(sc).compile()
sim = build_simulation(sc, progress=False)
t2 = time.perf_counter()
sim.run()
t3 = time.perf_counter()
out = {"import": t1 - t0, "build": t2 - t1, "first run": t3 - t2, "entries": {}}
module = sim.module  # the scene's own composition (a bed settled here has a composition of its own)
for name in codegen.ENTRY_POINTS:
    total = {"compiler_lock": 0.0, "llvm_lock": 0.0, "overloads": 0}
    for cres in getattr(module, name).overloads.values():  # one per signature the calls gave
        for k in ("compiler_lock", "llvm_lock"):
            total[k] += float(cres.metadata.get("timers", {}).get(k, 0.0))
        total["overloads"] += 1
    out["entries"][name] = total
out["key"] = module.COMPOSITION_KEY
print(json.dumps(out))
"""


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    extra = argv[argv.index("--") + 1:] if "--" in argv else []
    argv = argv[:argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--order", choices=("run", "warm-up"), default="run",
                   help="compile the entry points in the order a run first calls them (forces first), or in "
                        "warm_up's (run_chunk first, as Coupler.compile does)")
    a = p.parse_args(argv)
    sets = [s for s in extra if s != "--set"]
    runs = []
    for _ in range(a.repeats):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, SALTATION_CACHE=cache)
            r = subprocess.run([sys.executable, "-c", CHILD, a.order, *sets], env=env, capture_output=True, text=True,
                               check=True, timeout=1800)
            runs.append(json.loads(r.stdout.strip().splitlines()[-1]))
    print(machine_line())
    print(f"composition {runs[0]['key']}, {a.repeats} fresh processes, order {a.order}, medians [s]:")
    print(f"{'entry point':18s} {'compile':>8s} {'of it LLVM':>10s} {'signatures':>10s}")
    total = 0.0
    for name in runs[0]["entries"]:
        c = statistics.median(r["entries"][name]["compiler_lock"] for r in runs)
        llvm = statistics.median(r["entries"][name]["llvm_lock"] for r in runs)
        total += c
        print(f"{name:18s} {c:8.2f} {llvm:10.2f} {runs[0]['entries'][name]['overloads']:10d}")
    print(f"{'all entry points':18s} {total:8.2f}")
    for k in ("import", "build", "first run"):
        print(f"{k:18s} {statistics.median(r[k] for r in runs):8.2f} (wall)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
