"""A campaign member with a checkpoint at every ``output.checkpoint_interval`` against the same member with the
campaign's wall-time floor (campaign/tasks.py: CHECKPOINT_MIN_WALL_S), side by side.

    python benchmarks/checkpoint_floor.py [--campaign cessation] [--member 0] [--duration 3] [--pairs 2]

The member's scene (default the first of ``cessation``: sigma_phi 0, seed 1, 22 output windows, a checkpoint every
0.25 s of simulated time) is cut to ``--duration`` s and run whole ``--pairs`` times each way in this process,
alternating (after one warm-up run that compiles the step), as a campaign task runs it
(``application/runs.py: run_to_file`` into a scratch folder, from the member's settled bed). Printed: each run's
wall time and checkpoint count, the median of the pairs' ratios, and whether the two ways' outputs are the same bit
for bit (every variable but the wall times).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from saltation.application.bed import bed_for_scene
from saltation.application.runs import run_to_file
from saltation.campaign.spec import load_campaign
from saltation.campaign.tasks import CHECKPOINT_MIN_WALL_S, one_thread
from saltation.scene import load_scene


def same_output(a: Path, b: Path) -> bool:
    with xr.open_dataset(a) as x, xr.open_dataset(b) as y:
        names = sorted(k for k in x.variables if not k.startswith("wall_time"))
        if names != sorted(k for k in y.variables if not k.startswith("wall_time")):
            return False
        return all(np.asarray(x[k].values).tobytes() == np.asarray(y[k].values).tobytes() for k in names)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--campaign", default="cessation")
    p.add_argument("--member", type=int, default=0)
    p.add_argument("--duration", type=float, default=3.0, help="seconds simulated per run")
    p.add_argument("--pairs", type=int, default=2)
    a = p.parse_args(argv)
    one_thread()
    member = load_campaign(a.campaign).members[a.member]
    scene = load_scene(text=member.scene.to_toml(), overrides=[f"run.duration={a.duration} s"])
    grains = bed_for_scene(scene, progress=False)
    print(f"{member.label}, {a.duration:g} s simulated, a checkpoint every "
          f"{scene.si['output.checkpoint_interval']:g} s of it; floor {CHECKPOINT_MIN_WALL_S:g} s of wall time")
    ways = {"every": 0.0, "floor": CHECKPOINT_MIN_WALL_S}
    walls = {k: [] for k in ways}
    with tempfile.TemporaryDirectory() as tmp:
        run_to_file(scene, Path(tmp) / "warm.nc", grains=grains, progress=False)
        for pair in range(a.pairs):
            for name, floor in ways.items():
                t0 = time.perf_counter()
                r = run_to_file(scene, Path(tmp) / f"{name}.nc", grains=grains, progress=False,
                                checkpoint_min_wall=floor)
                walls[name].append(time.perf_counter() - t0)
                print(f"pair {pair + 1} {name:>5}: {walls[name][-1]:7.1f} s, "
                      f"{int(r.simulation.timings.get('checkpoint_count', 0))} checkpoints "
                      f"({r.simulation.timings.get('checkpoints', 0.0):.1f} s)", flush=True)
        same = same_output(Path(tmp) / "every.nc", Path(tmp) / "floor.nc")
    ratios = [e / f for e, f in zip(walls["every"], walls["floor"])]
    print(f"every / floor: {statistics.median(ratios):.3f} (median of {len(ratios)} pairs: "
          f"{', '.join(f'{r:.3f}' for r in ratios)}); outputs {'the same' if same else 'NOT the same'} bit for bit")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
