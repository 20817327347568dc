"""The checkpoint file: a large, mostly zero array (the per-height flux accumulators) is stored as its non-zero
elements and loads back bit for bit, and a run resumed from such a checkpoint continues bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from saltation import build_simulation, load_scene
from saltation.io import checkpoint


def _same_bits(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31), st.sampled_from([np.float64, np.int64, np.float32]),
       st.floats(0.0, 1.0), st.sampled_from([(70000,), (4, 300, 60), (2, 50000), (100, 100), (60000,)]))
def test_pack_and_unpack_give_back_every_array_bit_for_bit(seed, dtype, share, shape):
    """Zeros, -0.0 and NaN among random values, in shapes above and below the size at which arrays go sparse
    (65,536 elements):
    each array comes back with its dtype, shape and bytes; only large 8-byte arrays of few non-zeros are stored
    sparse, and those take less room than dense."""
    rng = np.random.default_rng(seed)
    a = (rng.standard_normal(shape) * (rng.random(shape) < share)).astype(dtype)
    if dtype is np.float64:
        a.reshape(-1)[:: 97] = -0.0
        a.reshape(-1)[5:: 1009] = np.nan
    small = rng.standard_normal((3, 5))
    state = {"Qz": a, "G": small, "step": np.array(12), "name": np.array("<f8")}
    packed = checkpoint.pack(state)
    back = checkpoint.unpack(packed)
    assert sorted(back) == sorted(state)
    for k in state:
        assert _same_bits(back[k], state[k]), k
    sparse = "Qz" not in packed
    nonzero = np.count_nonzero(np.ascontiguousarray(a).view(np.uint8).reshape(a.size, -1).any(axis=1))
    assert sparse == (a.size >= checkpoint.SPARSE_SIZE and a.dtype.itemsize == 8
                      and nonzero <= checkpoint.SPARSE_SHARE * a.size)
    assert "G" in packed and "step" in packed  # small arrays stay as they are
    if sparse:
        assert sum(v.nbytes for k, v in packed.items() if k.startswith("sparse__Qz")) < a.nbytes


def _sim(*overrides):
    scene = load_scene(overrides=["run.progress=false", "flow.shields=0.06", "run.duration=1 s", *overrides])
    return build_simulation(scene, progress=False, observers=[])


def test_a_run_resumed_from_a_sparse_checkpoint_continues_bit_for_bit(tmp_path):
    """The paper scene under a strong wind with two output windows: 400 steps, a checkpoint written to disk
    (its Qz stored sparse), read back into a new simulation, and 300 more steps give the uncut run's grains, wind
    and flux accumulators bit for bit."""
    whole = _sim()
    whole.advance(400)
    checkpoint.save(whole, tmp_path)
    whole.advance(300)
    path, state = checkpoint.newest(tmp_path)
    with np.load(path) as z:
        assert "Qz" not in z.files  # stored as its non-zero elements, of which there are some
        assert 0 < z["sparse__Qz__index"].size <= checkpoint.SPARSE_SHARE * state["Qz"].size
    resumed = _sim()
    resumed.restore(state)
    resumed.advance(300)
    assert np.count_nonzero(whole.Qz) > 0  # the windows have flux to keep
    for name in ("G", "u", "l", "Qz", "Qg"):
        assert _same_bits(getattr(resumed.state, name), getattr(whole.state, name)), name


def test_a_checkpoint_written_dense_still_loads(tmp_path):
    """A checkpoint of the format before the sparse arrays (every array dense) loads as it was written."""
    state = {"G": np.arange(12.0).reshape(3, 4), "Qz": np.zeros((2, 200, 200)), "step": np.array(5)}
    np.savez(tmp_path / "checkpoint_000000000005.npz", **state)
    _, back = checkpoint.newest(tmp_path)
    assert sorted(back) == sorted(state) and all(_same_bits(back[k], state[k]) for k in state)


def test_a_state_key_that_looks_like_a_stored_sparse_array_is_refused():
    """pack's stored names begin with "sparse__": a state array of such a name would be lost on reading, so it is
    refused when written."""
    with pytest.raises(ValueError, match="sparse__x"):
        checkpoint.pack({"sparse__x": np.zeros(3)})


def test_checkpoints_skipped_for_wall_time_leave_the_results_bit_for_bit(tmp_path):
    """A run that writes a checkpoint (and its partial output) every 1 ms of simulated time and the same run with a
    wall-time floor that skips every one of them (campaign/tasks.py: CHECKPOINT_MIN_WALL_S) give the same output
    file, every variable bit for bit: a checkpoint only reads the simulation."""
    import xarray as xr

    from saltation.application.runs import run_to_file

    scene = load_scene(overrides=["run.progress=false", "flow.shields=0.06", "run.duration=6 ms",
                                  "output.checkpoint_interval=1 ms"])
    every = run_to_file(scene, tmp_path / "every.nc", progress=False)
    none = run_to_file(scene, tmp_path / "none.nc", progress=False, checkpoint_min_wall=1e9)
    assert every.simulation.timings["checkpoint_count"] >= 5
    assert none.simulation.timings.get("checkpoint_count", 0) == 0
    with xr.open_dataset(tmp_path / "every.nc") as a, xr.open_dataset(tmp_path / "none.nc") as b:
        names = [k for k in a.variables if not k.startswith("wall_time")]
        assert sorted(names) == sorted(k for k in b.variables if not k.startswith("wall_time"))
        assert len(names) > 20
        for k in names:
            assert _same_bits(a[k].values, b[k].values), k


def test_the_wall_time_floor_skips_checkpoints_due_too_soon(tmp_path, monkeypatch):
    """With a floor, a checkpoint is written only once that much wall time has passed since the last one."""
    import time

    class Sim:
        timings: dict = {}
        dt = 1e-3

    saved = []
    w = checkpoint.CheckpointWriter(1e-3, tmp_path, min_wall=0.2)
    w.attach(Sim())
    monkeypatch.setattr(checkpoint, "save", lambda sim, folder: saved.append(time.perf_counter()))
    deadline = time.perf_counter() + 0.75
    while time.perf_counter() < deadline:
        w.fire(Sim())
        time.sleep(0.01)
    assert 2 <= len(saved) <= 4 and w.skipped >= 5  # 0.75 s with a floor of 0.2 s: 3 written (timer slack: 2-4)
    assert all(b - a >= 0.2 for a, b in zip(saved, saved[1:]))


def test_a_campaign_member_runs_with_the_wall_time_floor(tmp_path, monkeypatch):
    """campaign/tasks.py: run_member hands CHECKPOINT_MIN_WALL_S (or the task's own) to the run."""
    from saltation.campaign import tasks

    seen = []

    def fake_run(scene, out, **kw):
        seen.append(kw["checkpoint_min_wall"])
        raise RuntimeError("stop here")

    monkeypatch.setattr(tasks, "run_to_file", fake_run)
    text = "[run]\nduration = \"1 ms\"\n"
    base = {"scene": text, "output": str(tmp_path / "m.nc"), "bed": None, "digest": "d"}
    assert tasks.run_member(base)["ok"] is False
    assert tasks.run_member(base | {"checkpoint_min_wall_s": 5})["ok"] is False
    assert seen == [tasks.CHECKPOINT_MIN_WALL_S, 5.0] and tasks.CHECKPOINT_MIN_WALL_S >= 30
