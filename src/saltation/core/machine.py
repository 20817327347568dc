"""The kind of machine a run ran on: what decides whether another machine reproduces it bit for bit.

docs/reproduction.md ("Bit for bit, and where not"): the compiled step computes the same bits on any x86-64
(tests/test_reproducible.py), and the size draw does not depend on the CPU (laws/sizes.py). What can still
differ between machines is the C library's transcendental functions (the normal draws' tails, the Langevin
model's exp), chosen at run time by the CPU's features. A run's output names the machine kind, so that
``saltation campaign verify`` knows whether to compare bit for bit or statistically.

>>> from saltation.core.machine import machine_kind
>>> sorted(machine_kind())
['machine_cpu', 'machine_libc', 'machine_simd']
"""

from __future__ import annotations

import functools
import platform


@functools.cache
def machine_kind() -> dict[str, str]:
    """``machine_cpu`` (LLVM's name of the host CPU, what numba compiles for), ``machine_simd`` (the SIMD
    targets numpy dispatches to here) and ``machine_libc`` (the C library and its version)."""
    try:
        import llvmlite.binding as llvm

        cpu = str(llvm.get_host_cpu_name())
    except Exception:  # pragma: no cover - llvmlite without a host
        cpu = platform.machine()
    try:
        from numpy._core import _multiarray_umath as um

        simd = " ".join(f for f, on in um.__cpu_features__.items() if on and f in um.__cpu_dispatch__)
    except Exception:  # pragma: no cover - another numpy layout
        simd = ""
    libc = " ".join(platform.libc_ver()).strip() or platform.system()
    return {"machine_cpu": cpu, "machine_simd": simd, "machine_libc": libc}


def same_kind(a: dict, b: dict) -> bool | None:
    """Whether two machine descriptions (attributes of runs or records) are of one kind: the same CPU name and
    C library; None when either names none (records made before outputs named their machine)."""
    keys = ("machine_cpu", "machine_libc")
    if any(not a.get(k) for k in keys) or any(not b.get(k) for k in keys):
        return None
    return all(str(a[k]) == str(b[k]) for k in keys)
