"""A Simulation from a scene: the grains (file, cached or freshly settled bed), the checks, the observers.

:func:`build_simulation` is the one call from a scene to a ready engine; ``sim.run()`` then returns
the output Dataset, and :func:`run_scene` does both.

Example
-------
>>> from saltation import load_scene, build_simulation
>>> scene = load_scene(overrides=["grains.count=10", "bed.fixed_count=10", "domain.length=2.5 mm",
...                               "flow.model=none", "run.duration=0.5 ms", "bed.cache=false",
...                               "bed.placement_height=3 mm", "run.progress=false",
...                               "bed.max_settle_time=0.5 s", "bed.min_settle_time=0.01 s"])
>>> sim = build_simulation(scene)
>>> sim.n, sim.nm, sim.settings.duration
(20, 10, 0.0005)
"""

from __future__ import annotations

import numba
import numpy as np

from ..core.errors import SceneError
from ..engine.coupler import Coupler
from ..engine.simulation import Simulation
from ..io.grainfile import check_grains
from ..kernels.layout import D, X, Z
from ..kernels.state import Grains
from ..observe.fluxes import FluxAverages
from .bed import bed_for_scene, refuse_unstable_time_step, sample_key, settling_code
from .compose import coupler_for, metadata_of, scene_observers, settings_for, threads_of


def check_start_overlaps(sim: Simulation, limit: float):
    """Refuse a start with an overlap above ``limit`` of the smaller diameter (it would explode), as a
    SceneError of ``grains.overlap_limit`` naming both grains."""
    start, nbr = sim.start, sim.nbl[0]
    G = sim.G
    counts = np.diff(start)
    if counts.sum() == 0:
        return
    i = np.repeat(np.arange(sim.n), counts)
    j = nbr[: start[-1]]
    Lx = sim.params.lx
    dx = G[X, i] - G[X, j]
    dx -= Lx * np.floor(dx / Lx + 0.5)  # minimum image (periodic x)
    dist = np.hypot(dx, G[Z, i] - G[Z, j])
    frac = (0.5 * (G[D, i] + G[D, j]) - dist) / np.minimum(G[D, i], G[D, j])
    k = int(np.argmax(frac))
    if frac[k] > limit:
        ids = sim.user_index()
        raise SceneError("grains.overlap_limit", limit,
                         f"grains {ids[i[k]]} and {ids[j[k]]} start overlapping by {frac[k]:.1%} of the smaller diameter "
                         f"(at x = {G[X, i[k]]:.4g} m, z = {G[Z, i[k]]:.4g} m); separate them or "
                         "let them relax by raising grains.overlap_limit")


def build_simulation(scene, grains: Grains | None = None, coupler: Coupler | None = None, observers=None,
                     prepare_flow: bool = True, progress: bool | None = None, resume: dict | None = None,
                     on_failure=None) -> Simulation:
    """The Simulation of a scene.

    ``grains`` overrides the bed of the scene (otherwise ``grains.file`` or a
    prepared, cached bed is used); ``observers`` replaces the scene's
    (profiles, snapshots, progress and its ``[[observers]]``); the Eq. 14 fluxes
    (:class:`~saltation.observe.fluxes.FluxAverages`) come first in every run of a
    scene, whatever the observers; ``resume`` is a
    checkpoint's state (:func:`saltation.io.checkpoint.newest`);
    ``prepare_flow=False`` skips the initial flow of Sec. 2.3.
    """
    given = grains is not None
    if resume is not None:
        grains = Grains.from_G(resume["G"], int(resume["nm"]))
        prepare_flow = False
    if grains is None:
        refuse_unstable_time_step(scene, coupler.contact if coupler is not None else None)  # before settling
        grains = bed_for_scene(scene)
    grains = check_grains(grains.ordered(), scene.si["domain.length"], "grains")
    threads = threads_of(scene, grains.count)
    coupler = coupler or coupler_for(scene, threads)
    if coupler.parallel:
        numba.set_num_threads(threads)
    d_min = float(grains.d.min()) if grains.count else scene.si["bed.fixed_diameter"]
    settings = settings_for(scene, d_min, coupler.contact)
    observers = [FluxAverages(), *(scene_observers(scene, progress) if observers is None else observers)]
    limit = scene.si["grains.overlap_limit"]
    metadata = metadata_of(scene)
    metadata["threads"] = threads if coupler.parallel else 1
    if scene.grain_file() is None and not given:  # a generated bed: the sample and the code that settled it
        metadata.update(bed_sample_key=sample_key(scene), bed_settling_code=settling_code())
    return Simulation(coupler, grains, settings, observers, metadata=metadata, prepare_flow=prepare_flow,
                      on_failure=on_failure, resume=resume,
                      start_check=None if resume is not None else (lambda sim: check_start_overlaps(sim, limit)))


def run_scene(scene, **kw):
    """Build the scene's Simulation and run it; returns the output Dataset (keywords as build_simulation)."""
    return build_simulation(scene, **kw).run()
