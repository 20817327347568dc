"""A settled bed is keyed by the scene values of its sample and by the code that settles it, so a bed
made by other code (in the user cache or shipped with the package) is never used."""

import inspect

import pytest

from saltation import load_scene
from saltation.application import bed as bedmod
from saltation.kernels import loops


@pytest.fixture
def fresh_key(monkeypatch):
    bedmod.settling_code.cache_clear()
    yield
    bedmod.settling_code.cache_clear()


def _edited(module, edit):
    real = inspect.getsource

    def getsource(obj):
        text = real(obj)
        return edit(text) if obj is module else text

    return getsource


def test_a_change_in_the_settling_code_gives_a_new_key(fresh_key, monkeypatch):
    scene = load_scene()
    key = bedmod.sample_key(scene)
    # the contact loop, one operation changed
    monkeypatch.setattr(bedmod.inspect, "getsource",
                        _edited(loops, lambda t: t.replace("fx[i] += px", "fx[i] += 1.0 * px", 1)))
    bedmod.settling_code.cache_clear()
    assert bedmod.sample_key(scene) != key


def test_comments_and_docstrings_do_not_change_the_key(fresh_key, monkeypatch):
    scene = load_scene()
    key = bedmod.sample_key(scene)
    monkeypatch.setattr(bedmod.inspect, "getsource", _edited(loops, lambda t: t.replace(
        '"""Sec. 2.2 over the Verlet list', '"""(reworded) Sec. 2.2 over the Verlet list', 1) + "\n# a comment\n"))
    bedmod.settling_code.cache_clear()
    assert bedmod.sample_key(scene) == key


def test_the_key_depends_on_the_sample_not_on_the_wind():
    a, b = load_scene(overrides=["flow.shields=0.02"]), load_scene(overrides=["flow.shields=0.06"])
    assert bedmod.sample_key(a) == bedmod.sample_key(b)
    assert bedmod.sample_key(load_scene(overrides=["grains.seed=2"])) != bedmod.sample_key(a)


def test_the_shipped_bed_is_the_one_this_code_makes():
    """The package's bed of the paper scene has the key of this code (else it would be ignored and a
    fresh clone would settle it again): regenerate it with `saltation bed` when the settling code changes."""
    pkg, _ = bedmod.cache_paths(bedmod.sample_key(load_scene()))
    assert pkg.exists(), f"no shipped bed {pkg.name}: run saltation bed and ship it (docs/reproduction.md)"
