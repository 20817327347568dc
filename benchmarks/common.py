"""Shared pieces of the benchmarks: the states they start from.

``static``: the scene's settled bed with its initial wind (Sec. 2.3).
``transport``: the same scene after ``spinup`` seconds of the coupled run,
grains in flight; computed once and cached under ``$SALTATION_CACHE/bench``.
"""

from __future__ import annotations

import numpy as np

from saltation import load_scene
from saltation.core.paths import cache_dir
from saltation import build_simulation


def simulation_at(state: str, overrides=(), spinup: float = 0.3, scene=None) -> Simulation:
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
