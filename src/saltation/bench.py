"""``saltation bench``: grain-steps per second of a scene, and the compile time.

Measures, for each thread count, the wall time of ``--steps`` compiled
steps of the scene (default: the embedded paper scene) started from the
same state each repeat (the settled bed with its initial wind), and reports
the median over ``--repeats``. The compile time is measured in a fresh
process with an empty cache (cold) and again with the cache filled (warm).
This is a measurement to quote, not a test.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

from .application.bed import bed_for_scene
from .application.build import build_simulation
from .kernels.layout import Z, ZREF
from .scene import load_scene


def add_arguments(p):
    p.add_argument("scene", nargs="?", default=None, help="scene TOML file (default: the paper scene)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--steps", type=int, default=2000, help="steps per timed repeat (default 2000)")
    p.add_argument("--repeats", type=int, default=5, help="repeats; the median is reported (default 5)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="thread counts (default 1 2)")
    p.add_argument("--no-compile", action="store_true", help="skip the cold/warm compile measurement")
    p.add_argument("--json", default=None, help="also write the results as JSON here")
    p.add_argument("--compare-user-law", action="store_true",
                   help="also time the scene with benchmarks/user_law.py:UserDrag (a user's copy of the drag law)")


def _machine():
    import numba
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "numpy": numpy.__version__,
            "numba": numba.__version__}


def compile_times(scene_args) -> dict:
    """Cold and warm build+first-call time of the compiled step, each in a fresh process."""
    code = ("import time, sys; t=time.perf_counter(); from saltation import load_scene;"
            "from saltation.application.compose import coupler_for;"
            f"s=load_scene({scene_args[0]!r}, {scene_args[1]!r}); m=coupler_for(s).compile();"
            "import numpy as np; print(time.perf_counter()-t)")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, SALTATION_CACHE=tmp)
        for label in ("cold", "warm"):
            t0 = time.perf_counter()
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
            if r.returncode != 0:
                raise RuntimeError(r.stderr)
            out[f"{label}_build_s"] = float(r.stdout.strip().splitlines()[-1])
            out[f"{label}_process_s"] = time.perf_counter() - t0
    return out


def timed_steps(sim, steps: int, repeats: int, force_rebuild: bool = False) -> list[float]:
    """Wall seconds of ``steps`` compiled steps, ``repeats`` times, each from the simulation's current state
    (restored before every repeat; ``force_rebuild`` also rebuilds the list first, as at the start of a run)."""
    saved = sim.state.checkpoint()
    sim.advance(10)  # make sure everything is compiled
    times = []
    for _ in range(repeats):
        sim.state.restore(saved)
        if force_rebuild:
            sim.G[ZREF] = sim.G[Z] + 1e6
        t0 = time.perf_counter()
        sim.advance(steps)
        times.append(time.perf_counter() - t0)
    return times


def measure(scene, steps: int, repeats: int, threads: int, grains=None) -> dict:
    # the step of that many threads whatever the scene's size (the engine itself uses one thread below
    # run.parallel_min_grains)
    scene = load_scene(scene.tree, [("run.threads", threads), ("run.parallel_min_grains", 0)])
    sim = build_simulation(scene, grains=grains, observers=[], progress=False)
    times = timed_steps(sim, steps, repeats, force_rebuild=True)
    med = statistics.median(times)
    n = sim.n
    return {"threads": threads, "grains": n, "mobile": sim.nm, "steps": steps, "repeats": repeats,
            "median_s": med, "us_per_step": med / steps * 1e6, "ns_per_grain_step": med / steps / n * 1e9,
            "grain_steps_per_s": steps * n / med, "dt_s": sim.dt, "min_s": min(times), "max_s": max(times)}


def main(args) -> int:
    scene = load_scene(args.scene, args.overrides)
    info = {"machine": _machine(), "scene": args.scene or "<paper default>", "overrides": args.overrides}
    if not args.no_compile:
        info["compile"] = compile_times((args.scene, list(args.overrides)))
    rows = [measure(scene, args.steps, args.repeats, t) for t in args.threads]
    info["results"] = rows
    if args.compare_user_law:
        here = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
                            "benchmarks")
        sys.path.insert(0, os.getcwd())
        sys.path.insert(0, here)
        user = load_scene(args.scene, list(args.overrides) + ["drag.law=user_law:UserDrag"])
        bed = bed_for_scene(scene)  # the same bed for both
        pairs = []
        for _ in range(3):  # interleaved, so that machine noise hits both alike
            pairs.append((measure(scene, args.steps, args.repeats, 1, bed)["median_s"],
                          measure(user, args.steps, args.repeats, 1, bed)["median_s"]))
        info["user_law"] = {"builtin_median_s": statistics.median(p[0] for p in pairs),
                            "user_median_s": statistics.median(p[1] for p in pairs)}
    m = info["machine"]
    print(f"machine: {m['cpu']}, {m['cores']} cores; python {m['python']}, numpy {m['numpy']}, numba {m['numba']}")
    print(f"scene: {info['scene']} {' '.join(args.overrides)}; {rows[0]['grains']} grains "
          f"({rows[0]['mobile']} mobile), dt = {rows[0]['dt_s']:.3g} s, {args.steps} steps x {args.repeats} repeats")
    if "compile" in info:
        c = info["compile"]
        print(f"compile: cold {c['cold_build_s']:.1f} s, warm (numba cache) {c['warm_build_s']:.1f} s")
    print(f"{'threads':>7} {'us/step':>10} {'ns/grain-step':>14} {'grain-steps/s':>14}   (median; min-max us/step)")
    for r in rows:
        lo, hi = r["min_s"] / r["steps"] * 1e6, r["max_s"] / r["steps"] * 1e6
        print(f"{r['threads']:>7} {r['us_per_step']:>10.1f} {r['ns_per_grain_step']:>14.1f} "
              f"{r['grain_steps_per_s']:>14.3g}   ({lo:.1f}-{hi:.1f})")
    if "user_law" in info:
        u = info["user_law"]
        print(f"user drag law (benchmarks/user_law.py) vs built-in, 1 thread: "
              f"{u['user_median_s'] / args.steps * 1e6:.1f} vs {u['builtin_median_s'] / args.steps * 1e6:.1f} us/step "
              f"(ratio {u['user_median_s'] / u['builtin_median_s']:.3f})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(info, fh, indent=2)
    return 0


if __name__ == "__main__":  # pragma: no cover
    import argparse

    p = argparse.ArgumentParser(prog="python -m saltation.bench")
    add_arguments(p)
    sys.exit(main(p.parse_args()))
