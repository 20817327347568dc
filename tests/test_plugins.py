"""The plugin registry: entry-point groups, import paths, broken and conflicting plugins, `saltation plugins`."""

import importlib
import importlib.metadata
import math
import sys
import textwrap
import warnings
from pathlib import Path

import pytest

from saltation import SceneError, load_scene
from saltation.cli import main
from saltation.application.compose import coupler_for
from saltation.kernels.integrators import INTEGRATORS, SHADOWED, Integrator
from saltation.scene import registry

from conftest import grains, simulation


@pytest.fixture(autouse=True)
def fresh_registry():
    registry.refresh()
    yield
    registry.refresh()


def fake_entry_points(monkeypatch, tmp_path, module_source: str, eps: list[tuple[str, str, str]]):
    """Replace importlib.metadata.entry_points by one that yields ``eps`` = [(group, name, value)], with
    ``module_source`` importable as the module ``fake_plugins_<id>``; returns the module name."""
    modname = f"fake_plugins_{abs(hash(str(tmp_path))) % 10**8}"
    (tmp_path / f"{modname}.py").write_text(textwrap.dedent(module_source))
    monkeypatch.syspath_prepend(str(tmp_path))
    real = importlib.metadata.entry_points
    made = [importlib.metadata.EntryPoint(name, value.replace("MOD", modname), f"saltation.{group}")
            for group, name, value in eps]

    def entry_points(**kw):
        if "group" in kw:
            return [ep for ep in made if ep.group == kw["group"]]
        return real(**kw)

    monkeypatch.setattr(importlib.metadata, "entry_points", entry_points)
    monkeypatch.delitem(sys.modules, modname, raising=False)
    return modname


DRAG_MODULE = """
    import attrs, numba
    from saltation import DragLaw
    from saltation.laws.base import param

    @numba.njit(cache=True)
    def linear_kernel(p, wx, wz, d):
        c = 3.0 * 3.141592653589793 * p[0] * p[1] * d * p[2]
        return c * wx, c * wz

    @attrs.frozen
    class LinearA(DragLaw):
        \"\"\"Stokes drag times a factor (one of two plugins claiming the same name).\"\"\"
        name = "test-linear"
        kernel = linear_kernel
        factor: float = param(1.0, None, "multiplier on Stokes drag", minimum=0.0)

    @attrs.frozen
    class LinearB(LinearA):
        \"\"\"The same, from another package.\"\"\"
        name = "test-linear"

    @attrs.frozen
    class Shadow(LinearA):
        \"\"\"Claims the built-in name of the paper's drag law.\"\"\"
        name = "duran2012"

    class NotALaw:
        name = "test-not-a-law"
"""


def test_a_broken_plugin_is_a_warning_naming_it_and_other_runs_go_on(monkeypatch, tmp_path):
    mod = fake_entry_points(monkeypatch, tmp_path, DRAG_MODULE, [
        ("drag_laws", "test-broken", "no_such_module_xyz:Drag"),
        ("drag_laws", "test-linear", "MOD:LinearA"),
        ("drag_laws", "test-not-a-law", "MOD:NotALaw"),
    ])
    with pytest.warns(registry.PluginWarning) as record:
        scene = load_scene(overrides=["drag.law=test-linear", "drag.factor=2.0"])
    messages = [str(w.message) for w in record]
    broken = [m for m in messages if "'test-broken'" in m]
    assert len(broken) == 1
    assert "'no_such_module_xyz:Drag'" in broken[0] and "saltation.drag_laws" in broken[0]
    assert "ModuleNotFoundError" in broken[0] and "no_such_module_xyz" in broken[0]
    assert any("'test-not-a-law'" in m and "not a subclass of saltation.laws.drag.DragLaw" in m for m in messages)
    # the working plugin of the same group is registered and used; the default scene is unaffected
    assert type(scene.laws["drag"]).__name__ == "LinearA" and scene.laws["drag"].factor == 2.0
    assert type(scene.laws["drag"]).__module__ == mod
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # scanned once per process: no second warning
        assert type(load_scene().laws["drag"]).__name__ == "Duran2012Drag"
    assert "test-broken" not in registry.registered("drag_laws")
    assert [p.name for p in registry.problems("drag_laws")] == ["test-broken", "test-not-a-law"]


def test_two_plugins_with_one_name_are_an_error_naming_both(monkeypatch, tmp_path):
    mod = fake_entry_points(monkeypatch, tmp_path, DRAG_MODULE, [
        ("drag_laws", "test-linear", "MOD:LinearA"),
        ("drag_laws", "test-linear", "MOD:LinearB"),
    ])
    with pytest.raises(SceneError) as info:
        load_scene(overrides=["drag.law=test-linear"])
    msg = str(info.value)
    assert msg.startswith('drag.law = "test-linear": two implementations in saltation.drag_laws share the name')
    assert f"{mod}:LinearA" in msg and f"{mod}:LinearB" in msg
    # a scene that does not name it runs as before
    assert type(load_scene().laws["drag"]).__name__ == "Duran2012Drag"
    with pytest.raises(SceneError, match="share the name 'test-linear'"):
        registry.registered("drag_laws")


def test_a_plugin_that_takes_a_built_in_name_is_an_error_when_that_name_is_used(monkeypatch, tmp_path):
    mod = fake_entry_points(monkeypatch, tmp_path, DRAG_MODULE, [("drag_laws", "duran2012", "MOD:Shadow")])
    with pytest.raises(SceneError) as info:
        load_scene()  # the default scene names drag.law = "duran2012"
    msg = str(info.value)
    assert "saltation.laws.drag:Duran2012Drag (saltation 0.1.0 (built-in))" in msg
    assert f"{mod}:Shadow (entry point)" in msg


def test_the_same_class_reached_twice_is_one_implementation(monkeypatch, tmp_path):
    fake_entry_points(monkeypatch, tmp_path, DRAG_MODULE, [
        ("drag_laws", "test-linear", "MOD:LinearA"),
        ("drag_laws", "test-linear", "MOD:LinearA"),  # e.g. one distribution seen on two sys.path entries
        ("drag_laws", "duran2012", "saltation.laws.drag:Duran2012Drag"),  # a package re-exporting a built-in
    ])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(registry.implementations("drag_laws")["test-linear"]) == 1
        assert len(registry.implementations("drag_laws")["duran2012"]) == 1
    assert load_scene(overrides=["drag.law=test-linear"]).laws["drag"].factor == 1.0


def test_cli_lists_problems_and_exits_1(monkeypatch, tmp_path, capsys):
    fake_entry_points(monkeypatch, tmp_path, DRAG_MODULE, [
        ("drag_laws", "test-broken", "no_such_module_xyz:Drag"),
        ("drag_laws", "test-linear", "MOD:LinearA"),
        ("drag_laws", "test-linear", "MOD:LinearB"),
    ])
    assert main(["plugins", "drag_laws"]) == 1
    out = capsys.readouterr().out
    assert out.startswith("saltation.drag_laws  (interface saltation.laws.drag.DragLaw; scene key drag.law)")
    assert "  test-linear  ** CONFLICT **" in out
    assert 'factor = 1.0  [-]  multiplier on Stokes drag (>= 0)' in out
    problems = out[out.index("problems:"):]
    assert "'test-broken' = 'no_such_module_xyz:Drag'" in problems and "ModuleNotFoundError" in problems
    assert "share the name 'test-linear'" in problems


def test_cli_lists_every_group_with_origin_parameters_and_units(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for group in registry.all_groups():
        assert f"saltation.{group}  (interface " in out
        for name, impls in registry.implementations(group).items():
            assert f"\n  {name}\n      from {impls[0].origin}: {impls[0].value}\n" in out
    assert "from saltation 0.1.0 (built-in): saltation.laws.contact:LinearSpringDashpot" in out
    assert 'stiffness = "4.3 kg/s^2"  [kg/s^2]  normal spring constant k (Table 1) (> 0)' in out
    assert 'd50 = "250 um"  [m]  median grain diameter' in out
    assert "stages: drift 0.5 | force | kick 1 | drift 0.5" in out
    assert "arguments: interval" in out
    assert out.rstrip().endswith("no problems: every installed plugin loaded and every name is unique")


def test_integrators_go_through_the_registry():
    class KickDriftTwice(Integrator):
        name = "test-registry-kdk"
        stages = (("force",), ("kick", 1.0), ("drift", 1.0))

    impl = registry.implementations("integrators")["test-registry-kdk"]
    assert [i.cls for i in impl] == [KickDriftTwice] and impl[0].origin == f"defined in {__name__}"
    s = load_scene(overrides=["run.integrator=test-registry-kdk"])
    assert coupler_for(s).integrator is KickDriftTwice
    # the scene key also takes an import path, checked against the interface
    s = load_scene(overrides=["run.integrator=saltation.kernels.integrators:SymplecticEuler"])
    assert coupler_for(s).integrator is INTEGRATORS["symplectic-euler"]
    with pytest.raises(SceneError, match="expected a subclass of Integrator"):
        load_scene(overrides=["run.integrator=saltation.laws.drag:Duran2012Drag"])
    with pytest.raises(SceneError) as info:
        load_scene(overrides=["run.integrator=leapfrog"])
    assert str(info.value).startswith('run.integrator = "leapfrog": expected one of velocity-verlet, '
                                      'position-verlet, symplectic-euler')


def test_a_second_integrator_class_under_a_taken_name_is_an_error_naming_both():
    class First(Integrator):
        name = "test-registry-dup"
        stages = (("force",), ("kick", 1.0), ("drift", 1.0))

    class Second(Integrator):
        name = "test-registry-dup"
        stages = (("kick", 1.0), ("drift", 1.0), ("force",))

    try:
        assert INTEGRATORS["test-registry-dup"] is First  # not silently replaced
        with pytest.raises(SceneError) as info:
            load_scene(overrides=["run.integrator=test-registry-dup"])
        msg = str(info.value)
        assert f"{__name__}:{First.__qualname__}" in msg and f"{__name__}:{Second.__qualname__}" in msg
    finally:
        SHADOWED.remove(Second)
        del INTEGRATORS["test-registry-dup"]


def test_a_real_distribution_registers_a_law_an_integrator_and_an_observer(tmp_path, monkeypatch):
    """A throwaway installed distribution (dist-info with entry_points.txt on sys.path), found by the real
    importlib.metadata machinery: its drag law, integrator and observer are used by registered name."""
    (tmp_path / "fakeplug_dist_mod.py").write_text(textwrap.dedent("""
        import attrs, numba
        from saltation import DragLaw
        from saltation.kernels.integrators import Integrator
        from saltation.laws.base import param
        from saltation.observe.observers import Observer
        from saltation.observe.triggers import Periodic

        @numba.njit(cache=True)
        def zero_kernel(p, wx, wz, d):
            return 0.0 * wx, 0.0 * wz

        @attrs.frozen
        class ScaledNothing(DragLaw):
            \"\"\"A drag law that exerts no force.\"\"\"
            name = "test-dist-drag"
            kernel = zero_kernel
            scale: float = param("1 m/s", "[length]/[time]", "an unused speed", minimum=0.0)

        class Euler(Integrator):
            \"\"\"Force, kick, drift.\"\"\"
            name = "test-dist-euler"
            stages = (("force",), ("kick", 1.0), ("drift", 1.0))

        class StepCounter(Observer):
            \"\"\"Counts its firings, every ``every`` steps.\"\"\"
            name = "test-dist-counter"
            def __init__(self, every=10):
                self.every = every
                self.steps = []
            def attach(self, sim):
                self.trigger = Periodic(self.every)
            def fire(self, sim):
                self.steps.append(sim.step)
    """))
    info = tmp_path / "fakeplug_dist-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fakeplug-dist\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(textwrap.dedent("""
        [saltation.drag_laws]
        test-dist-drag = fakeplug_dist_mod:ScaledNothing

        [saltation.integrators]
        test-dist-euler = fakeplug_dist_mod:Euler

        [saltation.observers]
        test-dist-counter = fakeplug_dist_mod:StepCounter
    """))
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    impl = registry.implementations("drag_laws")["test-dist-drag"][0]
    assert impl.origin == "fakeplug-dist 0.1 (entry point)" and impl.value == "fakeplug_dist_mod:ScaledNothing"
    s = load_scene(overrides=["drag.law=test-dist-drag", "drag.scale=3 km/h", "run.integrator=test-dist-euler"])
    assert s.laws["drag"].scale == pytest.approx(3 / 3.6)
    assert coupler_for(s).integrator.__module__ == "fakeplug_dist_mod"
    counter = registry.resolve("observers", "test-dist-counter", "observers")(every=25)
    sim = simulation(grains([0.01], [0.05], [250e-6], vx=[0.1]), "run.duration=3 ms", observers=[counter])
    sim.run()
    assert counter.steps == list(range(25, sim.total_steps + 1, 25)) and len(counter.steps) > 3
    assert main(["plugins", "observers"]) == 0


def test_the_worked_example_of_docs_plugins_md(monkeypatch, tmp_path):
    """The law of docs/plugins.md ("A law in five parts"), registered through a fake entry point as its
    pyproject.toml declares it: named in a scene, its settling speed is the closed form of f = c rho d^2 w^2."""
    text = (Path(__file__).parents[1] / "docs" / "plugins.md").read_text()
    section = text[text.index("## A law in five parts"):]
    source = section[section.index("```python\n") + 10: section.index("\n```", section.index("```python"))]
    mod = fake_entry_points(monkeypatch, tmp_path, source, [("drag_laws", "power-law", "MOD:PowerLawDrag")])
    s = load_scene(overrides=["drag.law=power-law", "drag.coefficient=0.3"])
    law = s.laws["drag"]
    assert type(law).__module__ == mod and law.exponent == 2.0
    rho_f, nu, rho_p, g, d = 1.225, 1.4e-5, 2700.0, 9.81, 250e-6
    weight = (rho_p - rho_f) * math.pi / 6 * d**3 * g
    assert law.terminal_velocity(d, rho_p, rho_f, nu, g) == pytest.approx(math.sqrt(weight / (0.3 * rho_f * d * d)),
                                                                         rel=1e-10)
