"""Two threads against one, with the two timed in alternation: robust to a machine whose speed drifts.

    python benchmarks/threads_ratio.py [--tiles 1 16] [--mode coupled dem] [--threads 2] [--pairs 15] [--steps N]

For each size (the bed tiled ``--tiles`` times along x, as benchmarks/scaling.py does) and mode, builds in
one process the step the engine runs at one thread (``run.threads = 1``: the serial step) and the parallel
step at ``--threads`` threads (``run.parallel_min_grains = 0``), then times them in alternation,
``--pairs`` times: one repeat of ``--steps`` steps of the serial step, then one of the parallel step, each
from the same saved state with the list rebuilt first (``saltation.bench.timed_steps``). A pair's ratio is
serial time / parallel time, measured seconds apart, so a change in the machine's speed between pairs
(another tenant, a clock change) moves both of a pair's times and not their ratio as much. Prints the
median ratio with its quartiles, and the median time of each step.

Both steps live in one process and share numba's thread pool: the serial step never enters it, and the
parallel one runs with ``numba.set_num_threads(--threads)`` and its contact loop cut into as many ranges
(``sp[SP_RANGES]``), as the engine sets them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from scaling import DEM_ONLY, tiled  # noqa: E402

from saltation import build_simulation, load_scene  # noqa: E402
from saltation.application.bed import bed_for_scene  # noqa: E402
from saltation.bench import _machine, timed_steps  # noqa: E402
from saltation.io.grainfile import read_grain_file  # noqa: E402


def build(base, grains, k: int, mode: str, threads: int):
    Lx = base.si["domain.length"]
    overrides = [f"domain.length={k * Lx} m", f"bed.fixed_count={k * int(base.si['bed.fixed_count'])}",
                 f"run.threads={threads}", "run.parallel_min_grains=0", "run.progress=false", "grains.file="]
    if mode == "dem":
        overrides += DEM_ONLY
    return build_simulation(load_scene(base.tree, overrides), grains=tiled(grains, k, Lx), observers=[],
                            progress=False)


def alternate(serial, parallel, threads: int, steps: int, pairs: int) -> dict:
    """Times of ``pairs`` alternating repeats of the serial and the parallel step, and their ratios."""
    m = parallel.module
    ts, tp = [], []
    for _ in range(pairs):
        numba.set_num_threads(threads)
        parallel.sp[m.SP_RANGES] = threads
        ts += timed_steps(serial, steps, 1, force_rebuild=True)
        tp += timed_steps(parallel, steps, 1, force_rebuild=True)
    r = np.array(ts) / np.array(tp)
    q1, med, q3 = np.percentile(r, [25, 50, 75])
    return {"serial_us": statistics.median(ts) / steps * 1e6, "parallel_us": statistics.median(tp) / steps * 1e6,
            "ratio": med, "q1": q1, "q3": q3, "ratios": r.tolist()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tiles", type=int, nargs="+", default=[1, 16])
    p.add_argument("--mode", nargs="+", choices=["coupled", "dem"], default=["coupled", "dem"])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--pairs", type=int, default=15)
    p.add_argument("--steps", type=int, default=4000, help="steps per repeat at one tile (fewer for more tiles, "
                                                          "the same number of grain-steps)")
    p.add_argument("--bed", default=None, help="a bed file (default: the paper scene's bed)")
    a = p.parse_args(argv)
    base = load_scene(overrides=["run.progress=false"])
    grains = read_grain_file(Path(a.bed)) if a.bed else bed_for_scene(base, progress=False)
    rows = []
    for mode in a.mode:
        for k in a.tiles:
            serial = build(base, grains, k, mode, 1)
            parallel = build(base, grains, k, mode, a.threads)
            assert not serial.coupler.parallel and parallel.coupler.parallel
            steps = max(50, a.steps // k)
            r = alternate(serial, parallel, a.threads, steps, a.pairs)
            r.update(mode=mode, grains=serial.n, steps=steps)
            rows.append(r)
            sys.stderr.write(f"{mode} {serial.n}: {r['ratio']:.2f}x\n")
    mc = _machine()
    print(f"machine: {mc['cpu']}, {mc['cores']} cores; python {mc['python']}, numpy {mc['numpy']}, "
          f"numba {mc['numba']} ({numba.threading_layer()})")
    print(f"bed: {a.bed or 'the paper scene (sigma_phi = 0.5)'}, static; {a.pairs} alternating pairs per row")
    print(f"{'mode':>8} {'grains':>7} {'steps':>6} {'1 thread [us/step]':>19} {f'{a.threads} threads':>11} "
          f"{f'{a.threads} vs 1: median':>17} {'quartiles':>13}")
    for r in rows:
        print(f"{r['mode']:>8} {r['grains']:7d} {r['steps']:6d} {r['serial_us']:19.1f} {r['parallel_us']:11.1f} "
              f"{r['ratio']:16.2f}x {r['q1']:6.2f}-{r['q3']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
