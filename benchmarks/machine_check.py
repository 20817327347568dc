"""Does this machine give two cores, and do numba's threads use them? Run it beside any timing.

    python benchmarks/machine_check.py [--repeats 3]

Three measurements, each the median over ``--repeats``:

- a pure-Python loop in one process, then the same loop in two processes at once: on two free cores each
  of the two takes as long as the one alone (ratio 1.0); on one shared core, twice as long;
- a compute-bound numba ``prange`` loop (square roots, no memory traffic) and a streaming one (32 MB read
  and written) with one thread and with two: the speed-up numba's threads can give on this machine;
- the cost of one short parallel region (1,600 elements), the overhead a parallel step pays per region.

Nothing of saltation is imported: the figures say what the machine gives, not what the engine does with it.
The pure-Python loop alone also tracks the machine's speed over a sitting (a virtual machine may slow down
under its host's load: compare it with the figure at the start before trusting a later timing).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import platform
import statistics
import time

import numba
import numpy as np
from numba import njit, prange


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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args(argv)
    print(f"machine: {platform.processor() or platform.machine()}, {mp.cpu_count()} cpus; numba {numba.__version__}, "
          f"{numba.config.NUMBA_NUM_THREADS} threads available")
    one = statistics.median(_python_loop() for _ in range(a.repeats))
    pairs = []
    with mp.get_context("spawn").Pool(2) as pool:
        for _ in range(a.repeats):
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
        c = _timed(lambda: _compute(x, 2000), a.repeats)
        s = _timed(lambda: [_stream(big, out) for _ in range(50)], a.repeats) / 50
        r = _timed(lambda: [_stream(small, small_out) for _ in range(20_000)], a.repeats) / 20_000
        res[t] = (c, s, r)
        print(f"numba, {t} thread(s): compute {c:.3f} s, stream 32 MB {1e3 * s:.2f} ms, short region {1e6 * r:.1f} us")
    if 2 in res:
        print(f"two threads against one: compute {res[1][0] / res[2][0]:.2f}x, stream {res[1][1] / res[2][1]:.2f}x "
              f"(threading layer {numba.threading_layer()})")


if __name__ == "__main__":
    main()
