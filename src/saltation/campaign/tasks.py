"""What an executor runs: prepare one bed sample, run one member. Plain top-level functions of plain dicts.

Both return a dict instead of raising, so that any failure (a blow-up, a
full disk) comes back to the campaign as data, with its message, whatever
the executor; a remote exception need not survive pickling.

A member runs exactly as ``saltation run -o runs/<digest>.nc`` would: with
checkpoints (``output.checkpoint_interval``) in ``runs/<digest>.nc.checkpoints``,
its output rewritten at each checkpoint with ``complete = 0``, and, when that
folder holds a checkpoint of the same scene, resumed from it
(``saltation run --resume``). A member writes a checkpoint at most every
:data:`CHECKPOINT_MIN_WALL_S` of wall time (``task["checkpoint_min_wall_s"]``
sets another): at the default 0.25 s of simulated time a fast member would
write one every few seconds and spend up to a quarter of its time on them
(docs/performance.md, "Checkpoints of a run of many windows").
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from pathlib import Path

from ..application.bed import bed_for_scene, sample_key
from ..application.runs import resumable_state, run_to_file
from ..io.bedfile import read_bed, write_bed
from ..scene import load_scene


#: The least wall time [s] between two checkpoints of a member: a crash or a stop loses at most this much of it.
CHECKPOINT_MIN_WALL_S = 60.0


def one_thread():
    """One numba thread in this process (a campaign runs one member per process)."""
    import numba

    numba.set_num_threads(1)


def _where() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def prepare_sample(task: dict) -> dict:
    """Make the settled bed of one sample (``task``: ``scene`` TOML text, ``bed`` path, ``sample`` key).

    The bed comes from the package data or the user cache when it is there
    (``application.bed.bed_for_scene``), else it is settled (and cached); it is then
    written to ``task["bed"]`` in the campaign folder, where every member of
    the sample reads it.
    """
    t0 = time.perf_counter()
    try:
        one_thread()
        scene = load_scene(text=task["scene"])
        grains = bed_for_scene(scene, progress=False)
        path = Path(task["bed"])
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bed(path, grains, scene, {"sample_key": sample_key(scene)})
        return {"ok": True, "sample": task["sample"], "wall_s": time.perf_counter() - t0, "where": _where()}
    except Exception as exc:  # reported by the campaign, which goes on with the other samples
        return {"ok": False, "sample": task["sample"], "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(), "wall_s": time.perf_counter() - t0, "where": _where()}


def run_member(task: dict) -> dict:
    """Run one member (``task``: ``scene`` TOML text, ``output`` path, ``bed`` path or None, ``digest``).

    Returns ``{"ok": True, "wall_s", "steps", "resumed_from_s", ...}`` or
    ``{"ok": False, "error", "traceback", ...}``.
    """
    t0 = time.perf_counter()
    resumed = None
    try:
        one_thread()
        scene = load_scene(text=task["scene"])
        out = Path(task["output"])
        state = resumable_state(scene, out)
        bed = task.get("bed")
        grains = read_bed(bed) if bed and state is None else None
        result = run_to_file(scene, out, grains=grains, resume=state, progress=False,
                             checkpoint_min_wall=float(task.get("checkpoint_min_wall_s", CHECKPOINT_MIN_WALL_S)))
        resumed = result.resumed_from
        return {"ok": True, "digest": task["digest"], "wall_s": time.perf_counter() - t0,
                "steps": int(result.simulation.step), "resumed_from_s": resumed, "where": _where()}
    except Exception as exc:  # reported by the campaign, which goes on with the other members
        return {"ok": False, "digest": task["digest"], "error": f"{type(exc).__name__}: {exc}",
                "traceback": traceback.format_exc(), "wall_s": time.perf_counter() - t0,
                "resumed_from_s": resumed, "where": _where()}
