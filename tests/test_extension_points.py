"""The extension points of the kernel layer: per-grain state declared by a law, flags set from one
marker, the stage table, a cache key over every module the step depends on."""

import inspect

import attrs
import numpy as np
import pytest

from saltation.application.compose import coupler_for
from saltation.kernels import codegen, integrators, layout, loops, slabs
from saltation.kernels.state import ARRAYS
from saltation.laws.base import GrainField
from saltation.laws.drag import Duran2012Drag

from conftest import grains, scene, simulation


@attrs.frozen
class DragWithState(Duran2012Drag):
    """The paper's drag law, declaring two rows of per-grain state (as a turbulence law would)."""

    name = "test-drag-with-state"
    grain_state = (GrainField("ut", "m/s", "a velocity of the grain's own", initial=0.25),
                   GrainField("age", "s", "time since something happened"))


def test_a_law_that_declares_grain_state_gets_its_rows(tmp_path):
    s = scene(f"drag.law={__name__}:DragWithState", "flow.model=none", "run.progress=false")
    coupler = coupler_for(s)
    module = coupler.build()
    assert (module.DRAG_UT, module.DRAG_AGE, module.NROWS) == (layout.NROWS, layout.NROWS + 1, layout.NROWS + 2)
    plain = coupler_for(scene("flow.model=none")).build()
    assert plain is not module and plain.NROWS == layout.NROWS and not hasattr(plain, "DRAG_UT")
    sim = simulation(grains([0.01, 0.012], [0.05, 0.06], [250e-6, 300e-6]), f"drag.law={__name__}:DragWithState",
                     base=["flow.model=none", "run.progress=false", "bed.cache=false"])
    assert sim.G.shape[0] == layout.NROWS + 2
    assert np.all(sim.G[module.DRAG_UT] == 0.25) and np.all(sim.G[module.DRAG_AGE] == 0.0)
    # the declared rows are part of the state a checkpoint saves and restores
    sim.G[module.DRAG_AGE] = [1.0, 2.0]
    saved = sim.state_arrays()
    sim.G[module.DRAG_AGE] = -1.0
    sim.restore(saved)
    assert list(sim.G[module.DRAG_AGE]) == [1.0, 2.0]
    # and the physics of the base law is untouched: the two grains fall as with the plain law
    ref = simulation(grains([0.01, 0.012], [0.05, 0.06], [250e-6, 300e-6]),
                     base=["flow.model=none", "run.progress=false", "bed.cache=false"])
    sim.advance(500)
    ref.advance(500)
    np.testing.assert_array_equal(sim.G[: layout.NROWS], ref.G)


@pytest.mark.parametrize("threads", [1, 2])
def test_the_thread_count_decides_the_parallel_build(threads):
    module = coupler_for(scene(f"run.threads={threads}")).build()
    assert module.PARALLEL is (threads > 1)
    # the decorator really compiled with parallel=True (numba's target options of the contact loop)
    assert module.contact_forces.targetoptions.get("parallel", False) is (threads > 1)


def test_flags_come_from_one_marker_and_a_missing_flag_raises():
    src = inspect.getsource(loops)
    out = codegen.set_flags(src, {"PARALLEL": True, "HAS_DRAG": False})
    block = out.split(codegen.FLAGS_BEGIN)[1].split(codegen.FLAGS_END)[0]
    assert "PARALLEL = True" in block and "HAS_DRAG = False" in block and "HAS_FLOOR = True" in block
    assert out.replace(block, "") == src.replace(src.split(codegen.FLAGS_BEGIN)[1].split(codegen.FLAGS_END)[0], "")
    with pytest.raises(ValueError, match="flag NO_SUCH_FLAG appears 0 times"):
        codegen.set_flags(src, {"NO_SUCH_FLAG": 1})
    doubled = src.replace("PARALLEL = False\n", "PARALLEL = False\nPARALLEL = False\n", 1)
    with pytest.raises(ValueError, match="flag PARALLEL appears 2 times"):
        codegen.set_flags(doubled, {"PARALLEL": True})
    with pytest.raises(ValueError, match="exactly one"):
        codegen.set_flags(src.replace(codegen.FLAGS_BEGIN, ""), {"PARALLEL": True})
    # a comment mentioning the flag elsewhere in the template does not change what is set
    commented = src.replace("import math\n", "import math\n# PARALLEL = False is the default\n", 1)
    assert "PARALLEL = True" in codegen.set_flags(commented, {"PARALLEL": True}).split(codegen.FLAGS_END)[0]


def test_the_cache_key_changes_with_any_module_the_step_imports(monkeypatch):
    comp = coupler_for(scene()).composition()
    key = codegen.composition_key(comp)
    assert codegen.composition_key(comp) == key
    closure = codegen.source_closure(loops)
    for name in ("saltation.kernels.slabs", "saltation.kernels.layout", "saltation.kernels.params",
                 "saltation.laws.contact", "saltation.laws.base"):
        assert name in closure, name
    real = inspect.getsource

    def edited(obj):
        text = real(obj)
        return text + "\n# an edit\n" if obj is slabs else text

    monkeypatch.setattr(codegen.inspect, "getsource", edited)
    assert codegen.composition_key(comp) != key


def test_stages_come_from_the_stage_table():
    assert set(integrators.STAGE_KINDS) == {"kick", "drift", "force"}
    code = integrators.stage_code((("kick", 0.5), ("drift", 1.0), ("force",), ("kick", 0.5)))
    assert code[0] == "kick(G, nm, 0.5 * dt)" and code[1] == "drift(G, nm, 1.0 * dt, Lx)"
    with pytest.raises(TypeError, match="unknown stage"):
        type("Bad", (integrators.Integrator,), {"name": "", "stages": (("jump", 1.0),)})


def test_every_entry_point_takes_the_declared_arguments():
    module = coupler_for(scene()).build()
    names = [a.name for a in ARRAYS] + ["sp", "cp", "dp", "fp", "mp"]
    for entry in codegen.ENTRY_POINTS:
        params = list(inspect.signature(getattr(module, entry).py_func).parameters)
        start = 2 if entry == "run_chunk" else 0
        assert params[start: start + len(names)] == names, entry
