"""Checkpoints: the complete state of a run, written atomically, and exact restarts.

A checkpoint holds everything the next step depends on: the grain array
(positions, velocities, angular velocities, forces, list reference
positions), the Verlet list itself, the wind and mixing length, the
in-loop flux accumulators, the step counter and the observers' records. The
run uses no random numbers after the bed is made, so there is no generator
state to keep. A resumed run therefore continues bit for bit as the
uninterrupted one would (same machine, same thread count).

Files are ``checkpoint_<step>.npz`` in the run's checkpoint folder, written
to a temporary name, fsync'ed and renamed; the newest one that loads is used,
and the two newest are kept.

A large array that is mostly zero (the per-height flux accumulators ``Qz``: windows x grains x heights, zero
above each grain's highest hop) is stored as the positions and values of its non-zero elements, compared bit
by bit, so that -0.0 and NaN are kept as they are; it loads back as the same array, bit for bit. A
checkpoint written before this (every array dense) loads as before; one written by this version needs this
version (or a later one) to resume.
"""

from __future__ import annotations

import json
import time as _time
from pathlib import Path

import numpy as np

from ..core.atomic import write_atomic
from ..core.errors import SceneError
from ..observe.observers import Observer
from ..observe.triggers import Periodic

KEEP = 2
#: arrays of at least this many elements, of which at most this share is non-zero, are stored sparse
SPARSE_SIZE, SPARSE_SHARE = 1 << 16, 0.25
_SPARSE = "sparse__"  # a sparse array ``k`` is stored as sparse__k__shape, sparse__k__dtype, __index and __values


def pack(state: dict) -> dict:
    """``state`` with every large, mostly zero array of 8-byte numbers replaced by its shape, dtype, and the flat
    indices and values of its non-zero elements (non-zero bit patterns: -0.0 and NaN are kept)."""
    out = {}
    for k, a in state.items():
        if k.startswith(_SPARSE):
            raise ValueError(f"state array {k!r}: names beginning with {_SPARSE!r} are the checkpoint's own")
        a = np.asarray(a)
        if a.size >= SPARSE_SIZE and a.dtype.itemsize == 8 and a.dtype.kind in "fiu":
            index = np.flatnonzero(np.ascontiguousarray(a).view(np.uint64))
            if index.size <= SPARSE_SHARE * a.size:
                out[f"{_SPARSE}{k}__shape"] = np.array(a.shape, dtype=np.int64)
                out[f"{_SPARSE}{k}__dtype"] = np.array(a.dtype.str)
                out[f"{_SPARSE}{k}__index"] = index
                out[f"{_SPARSE}{k}__values"] = a.reshape(-1)[index]
                continue
        out[k] = a
    return out


def unpack(stored: dict) -> dict:
    """The state :func:`pack` was given, from what it returned (dense arrays pass through)."""
    out = {k: v for k, v in stored.items() if not k.startswith(_SPARSE)}
    for key in stored:
        if key.startswith(_SPARSE) and key.endswith("__shape"):
            k = key[len(_SPARSE):-len("__shape")]
            a = np.zeros(int(np.prod(stored[key])), dtype=np.dtype(str(stored[f"{_SPARSE}{k}__dtype"])))
            a[stored[f"{_SPARSE}{k}__index"]] = stored[f"{_SPARSE}{k}__values"]
            out[k] = a.reshape(tuple(int(n) for n in stored[key]))
    return out


def save(sim, folder) -> Path:
    """Write the state of ``sim`` as the newest checkpoint in ``folder``; prune older ones."""
    folder = Path(folder)
    state = pack(sim.state_arrays())
    path = folder / f"checkpoint_{sim.step:012d}.npz"
    write_atomic(path, lambda fh: np.savez(fh, **state))
    for old in sorted(folder.glob("checkpoint_*.npz"))[:-KEEP]:
        try:
            old.unlink()
        except OSError:
            pass
    return path


def newest(folder):
    """(path, state dict) of the newest checkpoint in ``folder`` that loads completely."""
    folder = Path(folder)
    for path in sorted(folder.glob("checkpoint_*.npz"), reverse=True):
        try:
            with np.load(path, allow_pickle=False) as z:
                state = unpack({k: z[k] for k in z.files})
            if "step" in state and "G" in state:
                return path, state
        except Exception:  # a truncated or corrupt file: try the previous one
            continue
    raise SceneError("--resume", str(folder), "expected a run folder with at least one valid checkpoint")


def write_run_info(folder: Path, scene, output: Path, notes: dict | None = None):
    """The run folder's ``scene.toml`` and ``run.json`` (the output file, and ``notes``: what the start of the run
    found that a resume cannot find again, such as ``initial_flow_note``, docs/physics.md Sec. 23)."""
    folder.mkdir(parents=True, exist_ok=True)
    write_atomic(folder / "scene.toml", lambda fh: fh.write(scene.to_toml().encode()))
    info = {"output": str(Path(output).resolve())}
    if notes:
        info["notes"] = dict(notes)
    write_atomic(folder / "run.json", lambda fh: fh.write(json.dumps(info).encode()))


def read_run_notes(folder: Path) -> dict:
    """The ``notes`` that :func:`write_run_info` kept in the run folder's ``run.json``; ``{}`` if none (or no
    readable run.json: :func:`read_run_info` is what reports that)."""
    try:
        notes = json.loads((Path(folder) / "run.json").read_text()).get("notes", {})
    except (OSError, ValueError, AttributeError):
        return {}
    return notes if isinstance(notes, dict) else {}


def read_run_info(folder: Path) -> tuple[Path, Path]:
    """(the run's scene file, its output file) of a run folder written by :func:`write_run_info`; a
    SceneError naming the folder and what it lacks otherwise."""
    folder = Path(folder)
    if not (folder / "scene.toml").exists():
        raise SceneError("--resume", str(folder), "expected a run folder (with scene.toml) written by saltation run")
    if not (folder / "run.json").exists():
        raise SceneError("--resume", str(folder), "expected a run folder with run.json (it names the output file) "
                                                  "beside scene.toml; this one has none")
    try:
        info = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError) as exc:
        raise SceneError("--resume", str(folder / "run.json"), f"cannot be read ({exc})") from None
    if not isinstance(info, dict) or not isinstance(info.get("output"), str):
        raise SceneError("--resume", str(folder / "run.json"), 'expected {"output": "<path of the run\'s output '
                                                               'file>"}, as saltation run writes it')
    return folder / "scene.toml", Path(info["output"])


class CheckpointWriter(Observer):
    """Every ``interval`` [s] of simulated time: a checkpoint, and the output so far (marked incomplete).

    It fires after the other observers of the same step, so their records
    up to that step are in the checkpoint. ``output`` (a
    :class:`~saltation.io.netcdf.NetCDFWriter`) writes the partial file.
    The wall time spent writing goes into ``sim.timings["checkpoints"]``.

    ``min_wall`` [s of wall time]: a checkpoint due less than this after the
    last one (or after the start) is skipped, so that a run whose
    ``interval`` passes in a few seconds of wall time does not spend a
    quarter of them writing (the campaign members: campaign/tasks.py). A
    checkpoint only reads the simulation, so the results do not depend on
    which are written (tests/test_checkpoint_format.py); a crash loses at
    most about ``min_wall`` of wall time plus one ``interval`` of simulated
    time. Default 0: every one.
    """

    name = "checkpoints"

    def __init__(self, interval: float, folder, output=None, min_wall: float = 0.0):
        self.interval = interval
        self.folder = folder
        self.output = output
        self.min_wall = float(min_wall)
        self.seconds = 0.0
        self.count = 0
        self.skipped = 0
        self._last = _time.perf_counter()

    def attach(self, sim):
        self.trigger = Periodic.every_time(self.interval, sim.dt)
        self._last = _time.perf_counter()

    def fire(self, sim):
        t0 = _time.perf_counter()
        if self.min_wall > 0.0 and t0 - self._last < self.min_wall:
            self.skipped += 1
            return
        save(sim, self.folder)
        if self.output is not None:
            self.output.write_partial(sim)
        self._last = _time.perf_counter()
        self.seconds += self._last - t0
        self.count += 1
        sim.timings["checkpoints"] = self.seconds
        sim.timings["checkpoint_count"] = self.count
