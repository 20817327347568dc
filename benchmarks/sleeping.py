"""Sleeping grains against the step without them: the run a user makes, side by side, alternating.

    python benchmarks/sleeping.py [--duration 0.5] [--repeats 3] [--set KEY=VALUE ...] [--sleep-set KEY=VALUE ...]

The default scene (the embedded paper scene: 1,500 mobile + 100 fixed grains, sigma_phi = 0.5, Theta = 0.04,
its shipped bed and steady start), one thread, ``--duration`` seconds simulated, run in one process with
``run.sleep.enabled`` false and true in turn (off, on, off, on ...; both steps compiled before the first timed
run). Printed per pair: the wall time of ``Simulation.run`` of each (the steady start excluded), their ratio,
the mean flux of the last tenth of the run and the share of mobile grains awake at the end; then the medians
over the pairs. ``--set`` applies to both, ``--sleep-set`` to the sleeping run only (its thresholds).

It is a speed figure, not a check of the physics: one seed, the start of transport. The error of sleeping is
the paired ensemble study of docs/accuracy.md (Sleeping grains).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from common import machine_line

from saltation import build_simulation, load_scene


def _run(overrides):
    sim = build_simulation(load_scene(overrides=overrides), progress=False)
    t = time.perf_counter()
    ds = sim.run()
    wall = time.perf_counter() - t
    q = ds["flux"].values
    return wall, float(np.mean(q[-max(1, len(q) // 10):])), sim.awake_fraction()


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=0.5, help="simulated seconds per run (default 0.5)")
    p.add_argument("--repeats", type=int, default=3, help="pairs (default 3)")
    p.add_argument("--set", dest="common", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--sleep-set", dest="sleep", action="append", default=[], metavar="KEY=VALUE")
    a = p.parse_args(argv)
    base = ["run.progress=false", *a.common]
    off = [*base, f"run.duration={a.duration} s"]
    on = [*off, "run.sleep.enabled=true", *a.sleep]
    for ov in (off, on):  # compile both steps (and settle the bed, if it is not shipped) before timing
        _run([*base, "run.duration=1 ms"] + (["run.sleep.enabled=true", *a.sleep] if ov is on else []))
    print(machine_line())
    print(f"default scene, one thread, {a.duration} s simulated; sleeping {' '.join(a.sleep) or 'at its defaults'}")
    print(f"{'pair':>4} {'off s':>8} {'on s':>8} {'ratio':>6} {'Q off':>10} {'Q on':>10} {'awake':>6}")
    rows = []
    for k in range(a.repeats):
        w0, q0, _ = _run(off)
        w1, q1, aw = _run(on)
        rows.append((w0, w1, w0 / w1, q0, q1, aw))
        print(f"{k + 1:>4} {w0:8.2f} {w1:8.2f} {w0 / w1:6.2f} {q0:10.3e} {q1:10.3e} {aw:6.3f}")
    med = [statistics.median(r[c] for r in rows) for c in range(6)]
    print(f"{'med':>4} {med[0]:8.2f} {med[1]:8.2f} {med[2]:6.2f} {med[3]:10.3e} {med[4]:10.3e} {med[5]:6.3f}")


if __name__ == "__main__":
    main()
