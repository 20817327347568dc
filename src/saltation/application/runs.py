"""One run to one file, used by ``saltation run`` and by every campaign member.

:func:`run_to_file` builds the Simulation of a scene, adds the writers (checkpoints every
``output.checkpoint_interval`` with the results so far, the netCDF file at the end, the VTK files
with ``output.vtk``), resumes from the newest checkpoint of the same scene when asked, and removes
the checkpoint folder after a run that completed (unless ``output.keep_checkpoints``).
A run that fails saves the state before the failing chunk and the failing state to
``OUT.failure.npz``.

Example
-------
>>> import tempfile, pathlib
>>> from saltation import load_scene
>>> from saltation.application.runs import run_to_file
>>> scene = load_scene(overrides=["grains.count=10", "bed.fixed_count=10", "domain.length=2.5 mm",
...                               "flow.model=none", "run.duration=0.5 ms", "bed.cache=false",
...                               "bed.placement_height=3 mm", "run.progress=false",
...                               "bed.max_settle_time=0.5 s", "bed.min_settle_time=0.01 s"])
>>> out = pathlib.Path(tempfile.mkdtemp()) / "run.nc"
>>> result = run_to_file(scene, out)
>>> result.path == out, out.exists(), result.dataset.attrs["complete"]
(True, True, 1)
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import attrs
import numpy as np

from ..core.atomic import write_atomic
from ..core.errors import SaltationError
from ..io import checkpoint
from ..io.netcdf import NetCDFWriter
from ..io.vtk import default_folder, export_vtk, require
from ..scene import load_scene
from .build import build_simulation


@attrs.frozen
class RunResult:
    """What :func:`run_to_file` did: the file, the Dataset, the Simulation, the time it resumed from."""

    path: Path
    dataset: object
    simulation: object
    resumed_from: float | None = None
    vtk: Path | None = None  # the .pvd collection of output.vtk


def checkpoint_folder(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".checkpoints")


def failure_saver(path):
    """An ``on_failure`` hook: the state before the failing chunk and the failing state, to ``path`` (.npz)."""
    path = Path(path)

    def save(sim, before: dict):
        try:
            write_atomic(path, lambda fh: np.savez(fh, failing_G=sim.G, failing_u=sim.u, stats=sim.stats, dt=sim.dt,
                                                   **{f"before_{k}": v for k, v in before.items()}))
        except (OSError, SaltationError):
            return None
        return path

    return save


def resumable_state(scene, out):
    """The newest checkpoint state of a run of exactly this scene to ``out``, or None."""
    folder = checkpoint_folder(out)
    if not (folder / "scene.toml").is_file():
        return None
    try:
        scene_file, _ = checkpoint.read_run_info(folder)
        if load_scene(scene_file).tree != scene.tree:
            return None
        return checkpoint.newest(folder)[1]
    except (SaltationError, OSError, ValueError):
        return None


def duration_note(sim, written=None) -> str | None:
    """One line when ``run.duration`` (``written``: as the scene writes it) is not a whole number of time
    steps: the duration simulated instead (``round(duration / dt)`` steps; the output attribute
    ``simulated_time_s``); None when it is."""
    simulated = sim.total_steps * sim.dt
    if abs(simulated - sim.duration) <= 1e-9 * max(sim.duration, sim.dt):
        return None
    asked = json.dumps(written) if isinstance(written, str) else f"{sim.duration:.10g} s"
    return (f"run.duration = {asked} is not a whole number of time steps dt = {sim.dt:.4g} s; simulating "
            f"{sim.total_steps} steps = {simulated:.7g} s ({(simulated - sim.duration) * 1e6:+.3g} us; output "
            "attribute simulated_time_s)")


def run_to_file(scene, out, *, grains=None, resume=None, progress: bool | None = None, notify=None,
                checkpoint_min_wall: float = 0.0) -> RunResult:
    """Run ``scene`` and write its netCDF to ``out``.

    ``resume`` is a checkpoint state (``True``: the newest checkpoint of this
    scene in ``OUT.checkpoints`` if there is one); ``grains`` overrides the
    scene's bed. With ``output.checkpoint_interval > 0`` a checkpoint and the
    results so far (``complete = 0``) are written at that interval.
    ``notify(line)`` is given what the user should know before the run starts
    (the duration simulated, when ``run.duration`` is not a whole number of steps; how the initial flow
    ended, when its steady march stalled and the still-air fallback started it).
    ``checkpoint_min_wall`` [s of wall time]: skip a checkpoint due sooner than this after the last one
    (:class:`~saltation.io.checkpoint.CheckpointWriter`; the results are the same).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    folder = checkpoint_folder(out)
    use_ckpt = scene.si["output.checkpoint_interval"] > 0
    if resume is True:
        resume = resumable_state(scene, out) if use_ckpt else None
    if resume is None and folder.exists() and use_ckpt:
        shutil.rmtree(folder, ignore_errors=True)  # a folder without a usable checkpoint: start again
    if scene.tree["output"]["vtk"]:  # fail before any work without meshio, not after the run
        require()
    sim = build_simulation(scene, grains=grains, resume=resume, progress=progress,
                           on_failure=failure_saver(out.with_name(out.name + ".failure.npz")))
    resumed = float(sim.time) if resume is not None else None
    if resume is not None and use_ckpt:  # what the start found, kept by the run that made the checkpoint
        sim.initial_note = checkpoint.read_run_notes(folder).get("initial_flow_note")
    for note in (duration_note(sim, scene.tree["run"]["duration"]), getattr(sim, "initial_note", None)):
        if notify is not None and note is not None:
            notify(note)
    writer = NetCDFWriter(out)
    if use_ckpt:
        if resume is None:
            note = getattr(sim, "initial_note", None)
            checkpoint.write_run_info(folder, scene, out, {"initial_flow_note": note} if note else None)
        sim.observers.append(checkpoint.CheckpointWriter(scene.si["output.checkpoint_interval"], folder, writer,
                                                         min_wall=checkpoint_min_wall))
    sim.observers.append(writer)
    ds = sim.run()
    if use_ckpt and not scene.tree["output"]["keep_checkpoints"]:
        shutil.rmtree(folder, ignore_errors=True)
    pvd = None
    if scene.tree["output"]["vtk"]:  # output.vtk: the snapshots for ParaView, OUT.vtk/ (docs/visualisation.md)
        pvd = export_vtk(ds, default_folder(out), stem=out.stem)
    return RunResult(out, ds, sim, resumed, pvd)
