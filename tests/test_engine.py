"""The Coupler: one compiled step per composition, user laws as fast as ours, stability refusal."""

import attrs
import numba
import numpy as np
import pytest

from saltation import SceneError
from saltation.application.compose import coupler_for
from saltation import build_simulation
from saltation.kernels import loops
from saltation.laws.base import param
from saltation.laws.drag import DragLaw

from conftest import VACUUM, grains, scene, simulation


@numba.njit(cache=True)
def stokes_kernel(p, wx, wz, d):
    """Stokes drag 3 pi rho_f nu d w [N]; p = (rho_f, nu, factor)."""
    c = 3.0 * np.pi * p[0] * p[1] * d * p[2]
    return c * wx, c * wz


@attrs.frozen
class StokesDrag(DragLaw):
    """A user's drag law: Stokes drag times a factor."""

    name = "test-stokes"
    kernel = stokes_kernel
    factor: float = param(1.0, None, "multiplier", minimum=0.0)


def test_parameter_sweep_does_not_recompile():
    a = coupler_for(scene("flow.shields=0.02")).build()
    b = coupler_for(scene("flow.shields=0.06", "contact.stiffness=5 N/m")).build()
    assert a is b


def test_unused_physics_is_not_compiled_in():
    full = coupler_for(scene()).build()
    bare = coupler_for(scene(*VACUUM, "grains.rotation=false")).build()
    assert full is not bare
    assert (full.FLOW_KIND, full.HAS_DRAG, full.HAS_ROTATION, full.HAS_FLOOR) == (2, True, True, True)
    assert (bare.FLOW_KIND, bare.HAS_DRAG, bare.HAS_ROTATION, bare.HAS_FLOOR) == (0, False, False, False)


def test_user_drag_law_by_import_path_runs_compiled_and_cached():
    s = scene(f"drag.law={__name__}:StokesDrag", "drag.factor=2.0", "flow.model=none", "contact.floor=false",
              "run.progress=false")
    assert isinstance(s.laws["drag"], StokesDrag) and s.laws["drag"].factor == 2.0
    module = coupler_for(s).build()
    assert module.CACHEABLE  # importable kernel: numba's disk cache is used
    d = 100e-6
    sim = build_simulation(s, grains=grains([0.01], [1.0], [d]), observers=[], prepare_flow=False, progress=False)
    # terminal velocity of Stokes drag x2: m g' = 2 * 3 pi rho nu d v
    m = 2700 * np.pi / 6 * d**3
    v_t = m * 9.81 * (1 - 1.225 / 2700) / (2 * 3 * np.pi * 1.225 * 1.4e-5 * d)
    sim.advance(int(10 * v_t / 9.81 / sim.dt))
    assert -sim.G[loops.VZ, 0] == pytest.approx(v_t, rel=1e-3)


def test_time_step_above_stability_limit_is_refused_with_the_limit():
    g = grains([0.01, 0.0103], [0.05, 0.05], [250e-6, 100e-6])
    with pytest.raises(SceneError) as info:
        simulation(g, "run.time_step=1e-4 s")
    msg = str(info.value)
    assert msg.startswith('run.time_step = "1e-4 s": expected a time step below the stability limit')
    assert "d = 100.0 um" in msg


def test_same_scene_same_result():
    g = grains(np.linspace(0.001, 0.02, 12), np.full(12, 0.002), np.full(12, 2e-4), vx=np.linspace(-1, 1, 12))
    base = ["flow.model=none", "run.progress=false", "bed.cache=false"]
    a = simulation(g.copy(), base=base)
    b = simulation(g.copy(), base=base)
    a.advance(3000)
    b.advance(3000)
    assert np.array_equal(a.G, b.G)


@pytest.mark.slow  # compiles the threaded step for itself (~50 s); tests/test_parallel_contacts.py checks the ranges
def test_parallel_contacts_match_the_serial_ones(rng):
    """run.threads = 2 compiles the parallel step: the half list cut into one range of owners per thread, each
    summing into its own buffer. It gives the serial forces to round-off and conserves momentum (each pair's force
    is added to one grain and subtracted from the other, as in the serial step)."""
    n = 80
    d = rng.uniform(80e-6, 400e-6, n)
    g = grains(0.005 + rng.uniform(0, 3e-3, n), 0.05 + rng.uniform(0, 3e-3, n), d, vx=rng.normal(0, 1, n),
               vz=rng.normal(0, 1, n), omega=rng.normal(0, 1e3, n))
    # the floor, 5 cm below the grains, never touches them in 100 steps; with it the parallel composition is the
    # one of test_fused_step's threaded DEM scene (one compile for both)
    serial = simulation(g.copy(), "grains.overlap_limit=10", "run.max_overlap=10", "contact.floor=true")
    par = simulation(g.copy(), "grains.overlap_limit=10", "run.max_overlap=10", "run.threads=2",
                     "run.parallel_min_grains=0", "contact.floor=true")
    assert par.coupler.parallel and not serial.coupler.parallel
    for row in (loops.FX, loops.FZ, loops.TQ):
        scale = np.abs(serial.G[row]).max()
        assert np.allclose(par.G[row], serial.G[row], rtol=0, atol=1e-12 * scale)
    m = par.G[loops.M, :n]
    p0 = np.array([np.sum(m * par.G[loops.VX, :n]), np.sum(m * par.G[loops.VZ, :n])])
    serial.advance(100)
    par.advance(100)
    assert np.allclose(par.G[loops.X], serial.G[loops.X], rtol=0, atol=1e-12)
    p1 = np.array([np.sum(m * par.G[loops.VX, :n]), np.sum(m * par.G[loops.VZ, :n])])
    assert np.allclose(p1, p0, rtol=0, atol=1e-13 * np.abs(m).max())
