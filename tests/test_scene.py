"""Scene loading: units checked by pint, one error naming key, value and expectation."""

import math

import pytest

from saltation import SceneError, load_scene
from saltation.scene import parse_override


def error(*overrides, source=None):
    with pytest.raises(SceneError) as info:
        load_scene(source, list(overrides))
    return str(info.value)


def test_wrong_unit_message():
    assert error('flow.shear_velocity=0.4 m') == 'flow.shear_velocity = "0.4 m": expected a velocity [length]/[time]'


def test_unknown_key_message():
    msg = error("contact.stifness=4.3")
    assert msg.startswith("contact.stifness = 4.3: unknown key; expected one of ")
    assert "stiffness" in msg


def test_unknown_section_message():
    assert error("wind.speed=3").startswith("wind = {speed = 3}: unknown section; expected one of domain")


def test_negative_diameter_message():
    assert error("grains.size.d50=-250 um") == 'grains.size.d50 = "-250 um": expected a length [length] > 0 m'
    assert error("bed.fixed_diameter=-1 mm") == 'bed.fixed_diameter = "-1 mm": expected a length [length] > 0 m'


def test_other_refusals():
    assert "expected a number >= 0" in error("grains.size.sigma_phi=-0.1")
    assert "expected a dimensionless number" in error('flow.shields="0.04 m"')
    assert "expected a time" in error("run.duration=5 kg")
    assert "expected a damping coefficient [mass]/[time]" in error("contact.normal_damping=2 kg")
    assert "expected an integer" in error("grains.count=1.5")
    assert "expected one of velocity-verlet" in error("run.integrator=leapfrog")


def test_shields_and_shear_velocity_are_exclusive_in_a_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[flow]\nshields = 0.05\nshear_velocity = "0.4 m/s"\n')
    assert "give either flow.shields or flow.shear_velocity, not both" in error(source=f)


def test_override_of_one_replaces_the_other(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[flow]\nshear_velocity = "0.4 m/s"\n')
    s = load_scene(f, ["flow.shields=0.04"])
    assert "shear_velocity" not in s.tree["flow"]
    expected = math.sqrt(0.04 * (2700 - 1.225) * 9.81 * 250e-6 / 1.225)  # Eq. 16
    assert s.si["flow.shear_velocity"] == pytest.approx(expected, rel=1e-12)
    s = load_scene(None, ["flow.shear_velocity=30 cm/s"])
    assert "shields" not in s.tree["flow"] and s.shear_velocity == pytest.approx(0.3)


def test_eq16_shields_numbers_of_docs_physics():
    """Theta = 0.01 ... 0.07 means u_* = 0.232 ... 0.615 m/s with Table 1."""
    assert load_scene(None, ["flow.shields=0.01"]).shear_velocity == pytest.approx(0.232, abs=1e-3)
    assert load_scene(None, ["flow.shields=0.07"]).shear_velocity == pytest.approx(0.615, abs=1e-3)


def test_units_are_converted_to_si():
    s = load_scene(None, ["grains.size.d50=0.25 mm", "run.duration=300 ms", "domain.length=2.5 cm"])
    assert s.si["grains.size.d50"] == pytest.approx(250e-6)
    assert s.si["run.duration"] == pytest.approx(0.3)
    assert s.si["domain.length"] == pytest.approx(0.025)


def test_override_values_are_toml_or_plain_strings():
    assert parse_override('run.duration="0.1 s"') == ("run.duration", "0.1 s")
    assert parse_override("run.duration=0.1 s") == ("run.duration", "0.1 s")
    assert parse_override("grains.count=20") == ("grains.count", 20)
    assert parse_override("contact.friction=inf") == ("contact.friction", math.inf)


def test_resolved_scene_round_trips_and_fills_defaults():
    s = load_scene()
    again = load_scene(text=s.to_toml())
    assert again.tree == s.tree
    assert s.tree["run"]["integrator"] == "position-verlet"
    assert s.tree["flow"]["mixing_length"]["kappa"] == 0.41


def test_time_step_forms():
    assert load_scene(None, ["run.time_step=2 us"]).si["run.time_step"] == ("time", pytest.approx(2e-6))
    assert load_scene(None, ["run.time_step=0.02"]).si["run.time_step"] == ("fraction", 0.02)
