"""Which loop bodies numba's LLVM turns into vector code on this machine: packed instructions in the machine code.

    python benchmarks/vectorisation_probe.py

Each probe is a small ``numba.njit`` loop over contiguous arrays with one feature of the contact loop
(``kernels/loops.py``); printed: the count of packed (``...pd``) and scalar (``...sd``) multiplies, square roots
and divides in its machine code (``inspect_asm``), and whether any packed instruction is there. No timing: it
tells whether a layout can vectorise at all before anyone times it. docs/performance.md (The contact loop in
blocks) quotes it.

- ``sqrt``: r = sqrt(x^2 + z^2);
- ``geometry``: the pair geometry with the touching test as a select;
- ``law, parameters read in the loop``: the spring-dashpot law of Table 1 (the clamp, the Coulomb cap) reading
  its parameter array ``p[k]`` inside the loop, as a law kernel does (``contact_kernel(cp, ...)``);
- ``law, parameters hoisted``: the same with ``p[k]`` read into scalars before the loop.
"""

from __future__ import annotations

import math
import re

import numba
import numpy as np


@numba.njit(error_model="numpy")
def sqrt(a, b, p, out):
    for i in range(a.size):
        out[i] = math.sqrt(a[i] * a[i] + b[i] * b[i])


@numba.njit(error_model="numpy")
def geometry(a, b, p, out):
    for i in range(a.size):
        r2 = a[i] * a[i] + b[i] * b[i]
        r = math.sqrt(r2)
        R = p.size * 1e-4
        out[i] = (R - r) * (1.0 / r) if r2 < R * R else 0.0


@numba.njit(error_model="numpy")
def law_in_loop(a, b, p, out):
    for i in range(a.size):
        fn = p[0] * a[i] + p[1] * b[i]
        if p[4] != 0.0:
            fn = max(fn, 0.0)
        cap = p[3] * fn if fn > 0.0 else p[5]
        out[i] = min(max(-p[2] * b[i], -cap), cap)


@numba.njit(error_model="numpy")
def law_hoisted(a, b, p, out):
    k0, k1, k2, k3, k4, k5 = p[0], p[1], p[2], p[3], p[4], p[5]
    for i in range(a.size):
        fn = k0 * a[i] + k1 * b[i]
        fn = max(fn, 0.0) if k4 != 0.0 else fn
        cap = k3 * fn if fn > 0.0 else k5
        out[i] = min(max(-k2 * b[i], -cap), cap)


PROBES = {"sqrt": sqrt, "geometry": geometry, "law, parameters read in the loop": law_in_loop,
          "law, parameters hoisted": law_hoisted}


def main():
    a, b, out = np.random.rand(128), np.random.rand(128), np.empty(128)
    p = np.array([1.0, 2.0, 3.0, 0.5, 0.0, 0.0])
    print(f"numba {numba.__version__}; counts of packed / scalar instructions in each probe's machine code")
    for name, f in PROBES.items():
        f(a, b, p, out)
        asm = next(iter(f.inspect_asm().values()))
        n = {op: len(re.findall(rf"\bv{op}\b", asm)) for op in ("mulpd", "mulsd", "sqrtpd", "sqrtsd", "divpd", "divsd")}
        packed = n["mulpd"] + n["sqrtpd"] + n["divpd"]
        print(f"{name:34s} mul {n['mulpd']}/{n['mulsd']}  sqrt {n['sqrtpd']}/{n['sqrtsd']}  div {n['divpd']}/"
              f"{n['divsd']}  vectorised: {'yes' if packed else 'no'}")


if __name__ == "__main__":
    main()
