"""The set-up the benchmarks share: the paper scene, its states, its bed tiled, timing helpers.

Not a benchmark itself. The scripts of this folder import it by name (``from common import ...``), which
works because Python puts a script's own folder first on ``sys.path``.

- ``simulation_at(state)``: the paper scene (or a given one) in a named state. ``static``: the settled bed
  under its initial wind (Sec. 2.3), what ``saltation bench`` times. ``transport``: the same scene
  ``spinup`` seconds (default 0.3 s, the peak of the transient) into the coupled run, grains in flight;
  computed once and cached under ``$SALTATION_CACHE/bench``.
- ``paper_bed(path)``: the paper scene (progress off) and its settled bed (sigma_phi = 0.5, 1500 mobile +
  100 fixed grains over Lx = 2.5 cm), or the bed of a file.
- ``tiled_simulation(base, grains, k, mode, threads)``: ``k`` copies of that bed side by side in a domain
  ``k Lx`` long (1,600, 6,400, 25,600 grains for k = 1, 4, 16; every tile the same bed, so the physics per
  grain is the same at every size), DEM only (``mode = "dem"``: no wind, no drag) or coupled, with the step
  of ``threads`` threads whatever the size (``run.parallel_min_grains = 0``).
- ``median_call(fn, calls)``: the median seconds per call of ``fn`` over 5 repeats of ``calls`` calls.
- ``engine_copy(sim)``: a copy of the grain array as the compiled step gets it (rows padded apart).
- ``law_params(sim)``: the compiled step's parameter arrays by name (``cp``, ``dp``, ``fp``, ``mp``, and
  ``tp`` with a turbulence model), for the scripts that call its loops one by one.
- ``machine_line()``: the CPU, cores and versions, printed beside every figure.
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from saltation import build_simulation, load_scene
from saltation.core.paths import cache_dir

#: the scene overrides of the DEM-only runs: no wind, no drag (contacts, floor, reduced gravity)
DEM_ONLY = ["flow.model=none", "drag.law=none"]


def machine_line() -> str:
    from saltation.bench import _machine

    m = _machine()
    return f"machine: {m['cpu']}, {m['cores']} cores; python {m['python']}, numpy {m['numpy']}, numba {m['numba']}"


def simulation_at(state: str, overrides=(), spinup: float = 0.3, scene=None):
    """A Simulation of the scene (default: the paper scene with ``overrides``) in the named state."""
    scene = scene or load_scene(None, list(overrides))
    if state == "static":
        return build_simulation(scene, observers=[], progress=False)
    if state != "transport":
        raise ValueError(state)
    # the transport state depends on the physics, not on the output or speed settings
    key = load_scene(scene.tree, [("output.path", "x"), ("run.threads", 1)]).digest()
    path = cache_dir() / "bench" / f"transport-{key}-{spinup:g}s.npz"
    if path.exists():
        with np.load(path) as f:
            st = {k: f[k] for k in f.files}
        return build_simulation(scene, observers=[], progress=False, resume=st)
    sim = build_simulation(scene, observers=[], progress=False)
    nsteps = int(round(spinup / sim.dt))
    print(f"preparing a transport state: {spinup} s of the scene ({nsteps} steps), cached in {path}", flush=True)
    done = 0
    while done < nsteps:
        k = min(200_000, nsteps - done)
        sim.advance(k)
        done += k
    st = sim.state_arrays()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **st)
    tmp.replace(path)
    return sim


def paper_bed(bed: str | None = None):
    """The paper scene (progress off) and its settled bed, or the bed of the file ``bed``."""
    from saltation.application.bed import bed_for_scene
    from saltation.io.grainfile import read_grain_file

    base = load_scene(overrides=["run.progress=false"])
    grains = read_grain_file(Path(bed)) if bed else bed_for_scene(base, progress=False)
    return base, grains


def tiled(g, k: int, Lx: float):
    """``k`` copies of the bed ``g`` side by side along x (copy j shifted by j Lx)."""
    from saltation.kernels.state import COLUMNS, Grains

    parts = []
    for j in range(k):
        c = g.copy()
        c.x = c.x + j * Lx
        parts.append(c)
    return Grains(*(np.concatenate([getattr(p, name) for p in parts]) for name in COLUMNS))


def tiled_simulation(base, grains, k: int, mode: str, threads: int, extra=()):
    """The scene ``base`` on ``k`` tiles of ``grains``, DEM only (``mode = "dem"``) or coupled, static bed."""
    Lx = base.si["domain.length"]
    overrides = [f"domain.length={k * Lx} m", f"bed.fixed_count={k * int(base.si['bed.fixed_count'])}",
                 f"run.threads={threads}", "run.parallel_min_grains=0", "run.progress=false", "grains.file=",
                 *extra]
    if mode == "dem":
        overrides += DEM_ONLY
    return build_simulation(load_scene(base.tree, overrides), grains=tiled(grains, k, Lx), observers=[],
                            progress=False)


def median_call(fn, calls: int, repeats: int = 5) -> float:
    """Median seconds per call of ``fn`` over ``repeats`` repeats of ``calls`` calls (after one untimed call)."""
    fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        out.append((time.perf_counter() - t0) / calls)
    return statistics.median(out)


def law_params(sim) -> dict:
    """The parameter arrays of the compiled step after ``sp``, by their names in its argument list."""
    if "param_arrays" in vars(sim):  # one array per filled law slot (saltation.laws.slots.SLOTS)
        return dict(sim.param_arrays)
    if "law_params" in vars(sim):
        return dict(zip(sim.coupler.composition().params()[1:], sim.law_params))
    return {k: getattr(sim, k) for k in ("cp", "dp", "fp", "mp")}  # an older revision's Simulation


def engine_copy(sim) -> np.ndarray:
    """A copy of the grain array the compiled step gets (its rows padded apart, ``RunState.G_engine``)."""
    engine = getattr(getattr(sim, "state", None), "G_engine", None)
    return (engine if engine is not None else sim.G).copy()
