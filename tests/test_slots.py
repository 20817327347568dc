"""The law slots are declared once (saltation.laws.slots.SLOTS): a slot added there, from outside the package,
is a scene section, a plugin group, a Coupler slot and a kernel slot of the compiled step, with nothing else
to edit. The slot of tests/slot_body_force.py puts a constant force on every mobile grain."""

import ast
import math
from pathlib import Path

import numpy as np
import pytest

import slot_body_force as bf
from saltation import load_scene
from saltation.application.build import build_simulation
from saltation.application.compose import coupler_for
from saltation.core.errors import SceneError
from saltation.kernels import codegen
from saltation.laws.slots import SLOTS, Slot
from saltation.scene import registry

ROW = Slot("body_force", "body_force", "law", "body_forces", bf.BodyForce, bf.NoBodyForce,
           (bf.NoBodyForce, bf.ConstantBodyForce), params="bp", optional=True, loops="slot_body_force",
           doc="a body force on every mobile grain")

RHO_P = 2650.0
D = 200e-6


@pytest.fixture
def body_force_slot():
    with SLOTS.added(ROW):
        yield ROW


def _free_grain_file(tmp_path) -> Path:
    """One mobile grain high above the floor, moving at 0.1 m/s, and nothing else."""
    path = tmp_path / "one.csv"
    path.write_text(f"x,z,d,vx,vz,omega,fixed\n0.001,0.01,{D},0.1,0,0,0\n")
    return path


def _scene(tmp_path, *extra):
    return load_scene(overrides=[f"grains.file={_free_grain_file(tmp_path)}", "domain.gravity=0 m/s^2",
                                 "drag.law=none", "flow.model=none", "run.duration=2 ms", "run.progress=false",
                                 "grains.density=2650 kg/m^3", *extra])


def test_a_new_slot_is_a_scene_section_and_a_plugin_group(body_force_slot):
    s = load_scene(overrides=["body_force.law=constant", "body_force.fx=1e-9 N"])
    assert isinstance(s.laws["body_force"], bf.ConstantBodyForce) and s.laws["body_force"].fx == 1e-9
    assert s.tree["body_force"] == {"law": "constant", "fx": "1e-9 N", "fz": "0 N"}
    assert isinstance(load_scene().laws["body_force"], bf.NoBodyForce)  # the slot's default
    assert registry.resolve("body_forces", "constant", "body_force.law") is bf.ConstantBodyForce
    assert "saltation.body_forces" in registry.listing()[0]
    with pytest.raises(SceneError, match=r"^body_force\.fx = .*expected"):
        load_scene(overrides=["body_force.law=constant", "body_force.fx=3 m"])
    with pytest.raises(SceneError, match=r'^body_force\.law = "none\.such": expected one of none, constant'):
        load_scene(overrides=["body_force.law=none.such"])


def test_outside_its_with_block_the_slot_does_not_exist(tmp_path):
    with SLOTS.added(ROW):
        pass
    assert "body_force" not in SLOTS
    with pytest.raises(SceneError, match="^body_force"):
        load_scene(overrides=["body_force.law=constant"])


def test_a_free_grain_accelerates_at_f_over_m(body_force_slot, tmp_path):
    """Newton's second law for the new slot's force alone: no gravity, no drag, no contact."""
    F = 3e-9  # N
    scene = _scene(tmp_path, "body_force.law=constant", f"body_force.fx={F} N")
    sim = build_simulation(scene, observers=[], progress=False)
    assert sim.coupler.composition().params() == ("sp", "cp", "dp", "fp", "mp", "bp")
    v0 = float(sim.grains().vx[0])
    sim.run()
    m = RHO_P * math.pi / 6.0 * D**3
    a = (float(sim.grains().vx[0]) - v0) / sim.time
    assert sim.time > 0 and abs(a - F / m) <= 1e-12 * F / m, (a, F / m)
    assert float(sim.grains().vz[0]) == 0.0  # fz = 0: nothing vertical


def test_a_scene_that_leaves_the_new_slot_empty_compiles_the_step_it_had_without_it(tmp_path):
    before = coupler_for(_scene(tmp_path)).composition()  # the slot does not exist yet
    with SLOTS.added(ROW):
        empty = coupler_for(_scene(tmp_path)).composition()  # body_force.law = "none": no kernel
        filled = coupler_for(_scene(tmp_path, "body_force.law=constant")).composition()
        assert "add_body_force" in codegen.generate_source(filled)[0]
        assert codegen.composition_key(filled) != codegen.composition_key(before)
    assert empty.params() == before.params() == ("sp", "cp", "dp", "fp", "mp")
    assert codegen.generate_source(empty)[0] == codegen.generate_source(before)[0]
    assert codegen.composition_key(empty) == codegen.composition_key(before)


# -- one table ---------------------------------------------------------------------------------------

#: every spelling a slot has somewhere: its name, section, name key path, group, kernel and parameter names
def _spellings():
    out = {}
    for s in SLOTS:
        names = {s.name, s.section, s.scene_key, s.group}
        if s.params is not None:
            names |= {s.params, s.kernel_name}
        for n in names:
            out[n] = s.name
    return out


def _literal_strings(node):
    if isinstance(node, ast.Dict):
        return [k.value for k in node.keys if isinstance(k, ast.Constant) and isinstance(k.value, str)]
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return [e.value for e in node.elts if isinstance(e, ast.Constant) and isinstance(e.value, str)]
    return []


def test_at_most_one_literal_table_in_the_package_names_four_slots():
    """A tuple, list, set or dict literal of the package naming four or more slots (in any of their spellings)
    is a second table of slots; the only one allowed is the slot table itself, which names each slot in a
    Slot(...) row rather than in such a literal."""
    spellings = _spellings()
    src = Path(__file__).resolve().parents[1] / "src" / "saltation"
    found = []
    for path in sorted(src.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            named = {spellings[v] for v in _literal_strings(node) if v in spellings}
            if len(named) >= 4:
                found.append(f"{path.relative_to(src)}:{node.lineno} names {sorted(named)}")
    assert len(found) <= 1, found
    assert not [f for f in found if not f.startswith("laws/slots.py")], found


def test_the_slot_table_is_consistent_with_the_laws_it_names():
    for s in SLOTS:
        assert all(issubclass(cls, s.interface) for cls in s.builtins), s.name
        assert s.default().name == s.default.name
        if s.params is not None and not s.optional:
            assert all(cls().step_kernel() is not None for cls in s.builtins), s.name
    assert len({s.name for s in SLOTS}) == len(SLOTS)
    assert np.all([s.scene_key.startswith(s.section + ".") for s in SLOTS])
