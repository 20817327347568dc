"""The kind of machine a run ran on: what decides whether another machine reproduces it bit for bit.

docs/reproduction.md ("Bit for bit, and where not"): the compiled step computes the same bits on any x86-64
(tests/test_reproducible.py; a znver1 record reproduced on a znver5), and the size draw does not depend on the
CPU (laws/sizes.py). What can differ between machines is numpy's SIMD kernels, which numpy picks at import by
the CPU's features (its AVX-512 ``power`` differs in the last bit from the C library's ``pow`` that the AVX2
path calls: the grains' volumes were ``d**3``, and records of engines before ``kernels/state.py:
sphere_volume`` depend on it), and the C library's transcendental functions (the normal
draws' tails, the Langevin model's exp). So a kind is numpy's SIMD targets and the C library, not the CPU's
name: two CPUs with the same targets compute the same bits. A run's output names all three, so that
``saltation campaign verify`` knows whether to compare bit for bit or statistically, and what to set
(:func:`simd_to_disable`) to make this machine compute as another did.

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
    """Whether two machine descriptions (attributes of runs or records) are of one kind: the same numpy SIMD
    targets and C library (the CPU's name where either names no SIMD targets); None when either names no CPU or
    C library (records made before outputs named their machine)."""
    if any(not a.get(k) for k in ("machine_cpu", "machine_libc")) or \
            any(not b.get(k) for k in ("machine_cpu", "machine_libc")):
        return None
    first = "machine_simd" if a.get("machine_simd") and b.get("machine_simd") else "machine_cpu"
    return all(str(a[k]) == str(b[k]) for k in (first, "machine_libc"))


def simd_to_disable(here: dict, there: dict) -> str | None:
    """The numpy SIMD targets to switch off here (``NPY_DISABLE_CPU_FEATURES``, set before numpy is imported) so
    that this machine dispatches as ``there`` did: the targets here that ``there`` lacks, space-separated; None
    when the two already agree, when ``there`` has targets this machine lacks (nothing to switch off makes them
    agree), or when either names none.

    >>> simd_to_disable({"machine_simd": "X86_V3 X86_V4 AVX512_ICL"}, {"machine_simd": "X86_V3"})
    'X86_V4 AVX512_ICL'
    >>> simd_to_disable({"machine_simd": "X86_V3"}, {"machine_simd": "X86_V3 X86_V4"}) is None
    True
    """
    mine, theirs = str(here.get("machine_simd") or "").split(), str(there.get("machine_simd") or "").split()
    if not mine or not theirs or mine == theirs or not set(theirs) <= set(mine):
        return None
    return " ".join(t for t in mine if t not in theirs)
