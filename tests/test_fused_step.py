"""The fused step (run.fuse_passes, kernels/loops.py "the fused step"): three passes over the grains per step
instead of one per integrator stage, and the same numbers as the stage loops bit for bit, for every built-in
integrator, the threaded step and the turbulence slot; stage sequences it cannot fuse fall back to the loops."""

import numpy as np
import pytest

from saltation.application.compose import coupler_for
from saltation.campaign.spec import member_digest
from saltation.kernels import codegen, integrators, loops

from conftest import grains, scene, simulation

#: a coupled scene of explicit grains: gravity, floor, drag and a dynamic wind started from the particle-free
#: profile; the grains fall through the wind onto the floor and onto each other (lists rebuilt, grains sorted)
COUPLED = ["run.progress=false", "bed.cache=false", "flow.shields=0.05", "flow.initial.mode=published",
           "flow.initial.spinup_steps=10", "run.overlap_action=count", "output.sample_interval=5"]
#: the same grains without wind or drag (gravity, floor, contacts): the integrators' stages and the chunked check,
#: at a lower compile cost
DEM = COUPLED + ["flow.model=none", "drag.law=none"]


def _pack(n, seed=3, Lx=0.025):
    """n grains of 150-350 um on a jittered lattice from 2 mm up, moving at random, numbered at random."""
    rng = np.random.default_rng(seed)
    d = rng.uniform(150e-6, 350e-6, n)
    cols = int(Lx / 400e-6)
    k = rng.permutation(n)
    x = (k % cols) * (Lx / cols) + 200e-6 + rng.uniform(-20e-6, 20e-6, n)
    z = 2e-3 + (k // cols) * 420e-6 + rng.uniform(-20e-6, 20e-6, n)
    return grains(x, z, d, vx=rng.normal(0.3, 0.2, n), vz=rng.normal(0, 0.2, n), omega=rng.normal(0, 300, n))


def _pair(n, steps, *overrides, base=COUPLED):
    """The same grains advanced ``steps`` steps by the fused step and by the stage loops."""
    out = []
    for fused in ("true", "false"):
        sim = simulation(_pack(n), *overrides, f"run.fuse_passes={fused}", base=base, prepare_flow=base is COUPLED)
        assert sim.coupler.fused == (fused == "true")
        sim.advance(steps)
        out.append((sim, sim.step))
    return out


def _assert_identical(a, b):
    assert np.array_equal(a.G, b.G)  # every row: positions, velocities, forces, skins, the drag record, ids
    assert np.array_equal(a.state.u, b.state.u) and np.array_equal(a.state.l, b.state.l)
    assert np.array_equal(a.stats, b.stats)
    assert np.array_equal(a.state.Qg, b.state.Qg) and np.array_equal(a.state.Qz, b.state.Qz)


# the default integrator in the quick suite; each other case compiles two steps of its own (fused and loops,
# ~30 s each), so it runs with -m slow (as do the threaded and turbulence cases below)
@pytest.mark.parametrize("integrator, base", [
    pytest.param("position-verlet", COUPLED, id="position-verlet-coupled", marks=pytest.mark.slow),
    pytest.param("velocity-verlet", DEM, id="velocity-verlet-dem"),
    pytest.param("symplectic-euler", DEM, id="symplectic-euler-dem", marks=pytest.mark.slow)])
def test_the_fused_step_gives_the_stage_loops_numbers_bit_for_bit(integrator, base):
    (a, na), (b, nb) = _pair(300, 1500, f"run.integrator={integrator}", base=base)
    assert na == nb == 1500
    assert a.stats[loops.ST_REBUILDS] > 3  # the lists were rebuilt (and the grains renumbered) on the way
    assert np.abs(a.G[loops.VZ, : a.nm]).max() > 0.05  # the grains move
    if base is COUPLED:
        assert np.abs(a.state.u).max() > 0.1 and np.abs(a.G[loops.FDX, : a.nm]).max() > 0  # wind and drag
    _assert_identical(a, b)


@pytest.mark.slow
def test_the_threaded_fused_step_with_chunks_gives_the_threaded_loops_numbers():
    """More mobile grains than one chunk of the list check (loops.CHECK_CHUNK): the chunked pass."""
    n = loops.CHECK_CHUNK + 300
    (a, _), (b, _) = _pair(n, 300, "run.threads=2", "run.parallel_min_grains=0", base=DEM)
    assert a.coupler.parallel and b.coupler.parallel and a.nm > loops.CHECK_CHUNK
    assert a.stats[loops.ST_REBUILDS] > 1
    _assert_identical(a, b)


@pytest.mark.slow
def test_the_fused_step_with_the_turbulence_slot_gives_the_loops_numbers():
    (a, _), (b, _) = _pair(300, 600, "flow.turbulence=langevin")
    assert np.abs(a.G[a.module.TURBULENCE_U, : a.nm]).max() > 0  # the fluctuations are on
    _assert_identical(a, b)


def test_the_fused_step_is_three_passes_and_the_loops_are_one_per_stage():
    fused = coupler_for(scene()).composition()
    ref = coupler_for(scene("run.fuse_passes=false")).composition()
    src_f = codegen.generate_source(fused)[0].split("# ---- composition ----")[1]
    src_r = codegen.generate_source(ref)[0].split("# ---- composition ----")[1]
    step_f = src_f.split("def run_chunk")[1].split("def forces")[0]
    step_r = src_r.split("def run_chunk")[1].split("def forces")[0]
    assert "fused_forces(" in step_f and "after_pass(" in step_f
    assert "kick(G" not in step_f and "drift(G" not in step_f and "grain_forces(" not in step_f
    assert step_r.count("drift(G") == 2 and step_r.count("kick(G") == 1 and "grain_forces(" in step_r
    # position Verlet's stages, per grain, in the generated passes
    assert "_drift_one(G, i, 0.5 * dt, Lx)" in src_f.split("def _before_forces")[1].split("@numba")[0]
    after = src_f.split("def _after_forces")[1]
    assert after.index("_kick_one(G, i, 1.0 * dt)") < after.index("_drift_one(G, i, 0.5 * dt, Lx)")
    assert codegen.composition_key(fused) != codegen.composition_key(ref)
    # the same numbers: the key is left out of a campaign member's digest
    assert member_digest(scene()) == member_digest(scene("run.fuse_passes=false"))


def test_stage_sequences_that_cannot_be_fused_run_the_stage_loops():
    kinds = integrators.STAGE_KINDS
    assert integrators.fused_stage_code((("force",), ("kick", 1.0), ("force",)), kinds) is None
    assert integrators.fused_stage_code((("kick", 1.0), ("drift", 1.0)), kinds) is None
    replaced = {**kinds, "kick": ("my_kick(G, nm, {h!r} * dt)",)}
    assert integrators.fused_stage_code((("force",), ("kick", 1.0), ("drift", 1.0)), replaced) is None
    no_call = {**kinds, "force": ("my_forces(G)",)}
    assert integrators.fused_stage_code((("force",), ("kick", 1.0)), no_call) is None
    step, before, after = integrators.fused_stage_code((("force",), ("kick", 1.0), ("drift", 1.0)), kinds)
    assert before == ["return"] and after == ["_kick_one(G, i, 1.0 * dt)", "_drift_one(G, i, 1.0 * dt, Lx)"]
    assert step[0].startswith("if not fused_forces(") and step[-1] == "after_pass(G, nm, cp, dt, Lx, sp, u, dp)"


def test_the_padded_row_stride_changes_no_number(monkeypatch):
    """The grain array's rows are an odd number of cache lines apart (kernels.state.padded_columns); the
    compiled step gets the padded array, Python the view of its n columns, and the numbers are those of an
    array without padding, bit for bit."""
    from saltation.kernels import state

    padded = simulation(_pack(300), base=DEM)
    assert padded.state.G_engine.shape[1] == state.padded_columns(300) > 300
    assert padded.G.shape[1] == 300 and np.shares_memory(padded.G, padded.state.G_engine)
    assert (padded.state.G_engine.strides[0] // state.CACHE_LINE) % 2 == 1
    monkeypatch.setattr(state, "padded_columns", lambda n: n)
    plain = simulation(_pack(300), base=DEM)
    assert plain.state.G_engine.shape[1] == 300
    padded.advance(800)
    plain.advance(800)
    assert padded.stats[loops.ST_REBUILDS] > 1
    assert not padded.state.G_engine[:, 300:].any()  # the padding columns are never written
    _assert_identical(padded, plain)
