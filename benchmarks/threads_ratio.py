"""Two threads against one, the two timed in alternation; and what the machine's two cores give.

    python benchmarks/threads_ratio.py [--tiles 1 16] [--mode coupled dem] [--threads 2] [--pairs 15]
                                       [--steps N] [--bed FILE] [--machine-check [--check-repeats 3]]
    python benchmarks/threads_ratio.py --machine-check --pairs 0      # the machine only

Measures the speed-up of the parallel step at ``--threads`` threads over the serial step (what the engine
runs at one thread), as docs/performance.md quotes it: ``--tiles 16 --mode coupled dem --pairs 9``.

Configuration: for each size (the paper bed tiled ``--tiles`` times along x, ``common.tiled_simulation``;
static) and mode, one process builds the serial step (``run.threads = 1``) and the parallel step
(``run.threads = --threads``, ``run.parallel_min_grains = 0``) and times them in alternation, ``--pairs``
times: one repeat of ``--steps`` steps (divided by the number of tiles) of the serial step, then one of the
parallel step, each from the same saved state with the list rebuilt first (``saltation.bench.timed_steps``).
A pair's ratio is serial time / parallel time, measured seconds apart, so a change in the machine's speed
between pairs (another tenant, a clock change) moves both times of a pair and not their ratio as much; a
second core shared with another tenant is not removed by it (each parallel region waits for its slower
thread). Prints the median ratio with its quartiles and the median time of each step. Both steps share
numba's thread pool: the serial step never enters it, the parallel one runs with
``numba.set_num_threads(--threads)`` and its contact loop cut into as many ranges (``sp[SP_RANGES]``), as the
engine sets them.

``--machine-check`` first measures the machine, nothing of saltation involved (each the median over
``--check-repeats``): a pure-Python loop alone and in two processes at once (ratio 1.0 on two free cores,
2.0 on one shared core; the loop alone also tracks the machine's speed over a sitting), numba's threads on
a compute-bound and on a streaming loop (32 MB) at one and two threads, and the cost of one short parallel
region (1,600 elements). Run it beside any timing on a shared machine.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import statistics
import time

import numba
import numpy as np
from common import machine_line, paper_bed, tiled_simulation
from numba import njit, prange

from saltation.bench import timed_steps


def _python_loop(n: int = 30_000_000) -> float:
    t = time.perf_counter()
    s = 0
    for i in range(n):
        s += i
    return time.perf_counter() - t


@njit(parallel=True, cache=False)
def _compute(a, reps):
    s = 0.0
    for i in prange(a.size):
        x = a[i]
        for _ in range(reps):
            x = np.sqrt(x * x + 1.0) * 0.999
        s += x
    return s


@njit(parallel=True, cache=False)
def _stream(a, b):
    for i in prange(a.size):
        b[i] = a[i] * 1.0001 + 0.5


def _timed(fn, repeats):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def machine_check(repeats: int) -> None:
    """What the machine gives: two cores or one, and numba's threads on compute, streaming, a short region."""
    print(f"cpus {mp.cpu_count()}; numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads available")
    one = statistics.median(_python_loop() for _ in range(repeats))
    pairs = []
    with mp.get_context("spawn").Pool(2) as pool:
        for _ in range(repeats):
            pairs.append(max(pool.map(_python_loop, [30_000_000] * 2)))
    two = statistics.median(pairs)
    print(f"python loop: {one:.2f} s alone, {two:.2f} s each with two processes at once: ratio {two / one:.2f} "
          "(1.0: two free cores; 2.0: one)")
    x = np.random.default_rng(0).random(200_000)
    big = np.random.default_rng(1).random(4_000_000)
    out = np.empty_like(big)
    small = np.random.default_rng(2).random(1600)
    small_out = np.empty_like(small)
    res = {}
    for t in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
        numba.set_num_threads(t)
        _compute(x, 10)
        _stream(big, out)
        _stream(small, small_out)
        c = _timed(lambda: _compute(x, 2000), repeats)
        s = _timed(lambda: [_stream(big, out) for _ in range(50)], repeats) / 50
        r = _timed(lambda: [_stream(small, small_out) for _ in range(20_000)], repeats) / 20_000
        res[t] = (c, s, r)
        print(f"numba, {t} thread(s): compute {c:.3f} s, stream 32 MB {1e3 * s:.2f} ms, short region {1e6 * r:.1f} us")
    if 2 in res:
        print(f"two threads against one: compute {res[1][0] / res[2][0]:.2f}x, stream {res[1][1] / res[2][1]:.2f}x "
              f"(threading layer {numba.threading_layer()})")
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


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
    p.add_argument("--pairs", type=int, default=15, help="alternating pairs per row (0: no step timed)")
    p.add_argument("--steps", type=int, default=4000, help="steps per repeat at one tile (fewer for more tiles, "
                                                          "the same number of grain-steps)")
    p.add_argument("--bed", default=None, help="a bed file (default: the paper scene's bed)")
    p.add_argument("--machine-check", action="store_true", help="first measure what the machine's cores give")
    p.add_argument("--check-repeats", type=int, default=3)
    a = p.parse_args(argv)
    print(machine_line())
    if a.machine_check:
        machine_check(a.check_repeats)
    if a.pairs <= 0:
        return 0
    base, grains = paper_bed(a.bed)
    rows = []
    for mode in a.mode:
        for k in a.tiles:
            serial = tiled_simulation(base, grains, k, mode, 1)
            parallel = tiled_simulation(base, grains, k, mode, a.threads)
            assert not serial.coupler.parallel and parallel.coupler.parallel
            steps = max(50, a.steps // k)
            r = alternate(serial, parallel, a.threads, steps, a.pairs)
            r.update(mode=mode, grains=serial.n, steps=steps)
            rows.append(r)
            print(f"{mode} {serial.n}: {r['ratio']:.2f}x", flush=True)
    print(f"threading layer {numba.threading_layer()}; bed: {a.bed or 'the paper scene (sigma_phi = 0.5)'}, static; "
          f"{a.pairs} alternating pairs per row")
    print(f"{'mode':>8} {'grains':>7} {'steps':>6} {'1 thread [us/step]':>19} {f'{a.threads} threads':>11} "
          f"{f'{a.threads} vs 1: median':>17} {'quartiles':>13}")
    for r in rows:
        print(f"{r['mode']:>8} {r['grains']:7d} {r['steps']:6d} {r['serial_us']:19.1f} {r['parallel_us']:11.1f} "
              f"{r['ratio']:16.2f}x {r['q1']:6.2f}-{r['q3']:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
