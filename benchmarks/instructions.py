"""Instructions per grain-step of the compiled step and of each stage, counted by the CPU (Linux perf events).

    python benchmarks/instructions.py [--mode dem|coupled] [--bed FILE] [--set KEY=VALUE ...] [--steps N]
    PYTHONPATH=/path/to/other/checkout/src python benchmarks/instructions.py ...   # another revision

A time is only as steady as the machine: on a shared VM the same step can take 1.5 times as long from one
minute to the next. The number of instructions a step retires is the same from run to run (to a few in
10^4 here), so a change to the compiled code shows in it whatever the load. It is not a speed: an
instruction can be a vector of eight grains or a cache miss; a figure of speed still needs the timed
benchmarks (``scaling.py``, ``saltation bench``) side by side.

The scene is the paper scene (its shipped bed, or ``--bed``), static, one thread; ``dem`` switches the wind
and the drag off. Counted, each on the same state, in user space only:

- ``step``: ``Simulation.advance(N)`` per step and grain (the whole compiled step, list rebuilds, flow and
  accumulator updates at their intervals, the call from Python spread over the N steps);
- each stage of the step called on its own (``list check``, ``body forces``, ``contacts``, ``floor``,
  ``kick``, ``drift``, and, where the revision has the fused step, its two passes ``fused_forces``, which
  includes the contacts, and ``after_pass``), per call and grain.

docs/performance.md quotes ``--mode coupled`` and ``--mode dem`` (and the same run of three revisions on one
``--bed``, each with its own ``PYTHONPATH``).

Needs ``perf_event_open`` for the process's own counter (``/proc/sys/kernel/perf_event_paranoid`` at 2 or
below, the default of most distributions).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import platform
import struct

import numpy as np

#: perf_event_open's system call number
_SYSCALL = {"x86_64": 298, "aarch64": 241}
_PERF_TYPE_HARDWARE = 0
_PERF_COUNT_HW_INSTRUCTIONS = 1
_EXCLUDE_KERNEL = 1 << 5
_EXCLUDE_HV = 1 << 6


class _EventAttr(ctypes.Structure):
    # struct perf_event_attr up to its flags word; the kernel reads ``size`` bytes, the rest zero
    _fields_ = [("type", ctypes.c_uint32), ("size", ctypes.c_uint32), ("config", ctypes.c_uint64),
                ("sample_period", ctypes.c_uint64), ("sample_type", ctypes.c_uint64),
                ("read_format", ctypes.c_uint64), ("flags", ctypes.c_uint64), ("reserved", ctypes.c_uint8 * 64)]


class InstructionCounter:
    """The user-space instructions retired by this thread, read with :meth:`read`."""

    def __init__(self):
        number = _SYSCALL.get(platform.machine())
        if number is None:
            raise SystemExit(f"instructions.py: perf_event_open is not wired for {platform.machine()!r}")
        attr = _EventAttr(type=_PERF_TYPE_HARDWARE, size=ctypes.sizeof(_EventAttr),
                          config=_PERF_COUNT_HW_INSTRUCTIONS, flags=_EXCLUDE_KERNEL | _EXCLUDE_HV)
        libc = ctypes.CDLL(None, use_errno=True)
        fd = libc.syscall(number, ctypes.byref(attr), 0, -1, -1, 0)
        if fd < 0:
            err = ctypes.get_errno()
            raise SystemExit(f"instructions.py: perf_event_open failed ({os.strerror(err)}); is "
                             "/proc/sys/kernel/perf_event_paranoid above 2, or the machine without counters?")
        self.fd = fd

    def read(self) -> int:
        return struct.unpack("Q", os.read(self.fd, 8))[0]

    def per_call(self, fn, calls: int) -> float:
        """Instructions per call of ``fn`` (after one call that is not counted)."""
        fn()
        start = self.read()
        for _ in range(calls):
            fn()
        return (self.read() - start) / calls


def count(sim, counter: InstructionCounter, steps: int, calls: int) -> dict:
    """Instructions per grain: of a step (``advance``) and of each compiled stage, on copies of the state."""
    from numba.typed import List

    m = sim.module
    n, nm = sim.n, sim.nm
    from common import law_params

    sp = sim.sp
    cp, dp = law_params(sim)["cp"], law_params(sim)["dp"]
    Lx = sp[m.SP_LX]
    out = {"step": counter.per_call(lambda: sim.advance(steps), 3) / steps / n}
    engine = getattr(getattr(sim, "state", None), "G_engine", None)
    G = (engine if engine is not None else sim.G).copy()  # the array the compiled step gets (padded rows)
    stats = np.zeros_like(sim.stats)
    start = sim.start.copy()
    nbl = List()
    nbl.append(sim.nbl[0].copy())
    m.build_neighbours(G, n, nm, Lx, sp[m.SP_SKIN], start, nbl, stats, sp[m.SP_HORIZON])
    u = sim.u.copy()
    nz = int(sp[m.SP_NZ])
    stage = {
        "list check": lambda: m.needs_rebuild(G, nm, Lx, 0.5 * sp[m.SP_SKIN], 1e30, stats),
        "body forces": lambda: m.body_and_fluid_forces(G, n, nm, sp[m.SP_G], u, sp[m.SP_DZ], nz, sp[m.SP_ZTOP], dp),
        "contacts": lambda: m.contact_forces(G, n, start, nbl[0], Lx, cp, 1e30, sp[m.SP_DMIN], stats, False),
    }
    if m.HAS_FLOOR:
        stage["floor"] = lambda: m.floor_forces(G, nm, cp)
    stage["kick"] = lambda: m.kick(G, nm, 0.0)
    stage["drift"] = lambda: m.drift(G, nm, 0.0, Lx)
    if hasattr(m, "fused_forces"):
        stage["fused_forces (with the contacts)"] = lambda: m.fused_forces(G, n, nm, start, nbl, u, sp, cp, dp, stats,
                                                                          0.0)
        stage["after_pass"] = lambda: m.after_pass(G, nm, cp, 0.0, Lx, sp, u, dp)
    for name, fn in stage.items():
        out[name] = counter.per_call(fn, calls) / n
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mode", choices=["dem", "coupled"], default="coupled")
    p.add_argument("--bed", default=None, help="a bed file (default: the paper scene's bed)")
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--steps", type=int, default=500, help="steps per counted call of advance")
    p.add_argument("--calls", type=int, default=200, help="counted calls of each stage")
    p.add_argument("--json", default=None)
    a = p.parse_args(argv)
    import saltation
    from saltation import build_simulation, load_scene

    overrides = ["run.progress=false", "run.threads=1", *a.overrides]
    if a.bed:
        overrides.append(f"grains.file={a.bed}")
    if a.mode == "dem":
        overrides += ["flow.model=none", "drag.law=none"]
    sim = build_simulation(load_scene(overrides=overrides), observers=[], progress=False)
    sim.advance(200)  # compiled, lists built, past the first steps
    counter = InstructionCounter()
    res = count(sim, counter, a.steps, a.calls)
    print(f"saltation {saltation.__file__}: {a.mode}, {sim.n} grains ({sim.nm} mobile), overrides {a.overrides}")
    print(f"{'part':34s} {'instructions per grain':>24s}")
    for k, v in res.items():
        print(f"{k:34s} {v:24.1f}")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump({"mode": a.mode, "grains": sim.n, "overrides": a.overrides, "per_grain": res}, fh, indent=1)


if __name__ == "__main__":
    main()
