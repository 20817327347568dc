"""A settled bed is keyed by the scene values of its sample and by the code that settles it, so a bed
made by other code (in the user cache or shipped with the package) is never used."""

import inspect

import numpy as np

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


def test_packaging_the_shipped_paper_bed_matches_the_settling_code():
    """A packaging check, not a physics test: the package ships the settled bed of the paper scene under the
    key of the code that settles it (docs/scene.md, the bed cache; the key digests application/bed.py,
    compose.py, engine/coupler.py, engine/simulation.py and every module of kernels/ and laws/), so that
    `saltation run` starts at once on a fresh install. Any edit to that code changes the key, and this test
    fails until the bed is settled again and shipped; it says nothing about whether the edit is right."""
    key = bedmod.sample_key(load_scene())
    pkg, _ = bedmod.cache_paths(key)
    beds = pkg.parent
    old = sorted(p.name for p in beds.glob("*.nc"))
    assert pkg.exists(), (
        f"packaging check (not physics): the shipped paper bed is not the one this settling code makes. "
        f"The code that settles beds changed (docs/scene.md, the bed cache), so the paper scene's bed has the new "
        f"key {key}. Settle it again and ship it in place of the old one ({', '.join(old) or 'none'}):\n"
        f"    saltation bed src/saltation/scene/paper.toml -o {beds}/{key}.nc\n"
        + "".join(f"    git rm {beds}/{name}\n" for name in old)
        + f"    git add {beds}/{key}.nc\n"
        f"(src/saltation/scene/paper.toml is the embedded paper scene.)")


SETTLE = ["grains.count=60", "bed.fixed_count=10", "domain.length=2.5 mm", "bed.placement_height=6 mm",
          "bed.min_settle_time=0.05 s", "bed.cache=false", "run.progress=false"]


def _bed(*overrides):
    return bedmod.prepare_bed(load_scene(overrides=SETTLE + list(overrides)), progress=False)[0]


def test_the_settling_medium_and_the_kept_velocities_define_the_sample():
    base = load_scene(overrides=SETTLE)
    keys = {bedmod.sample_key(load_scene(overrides=SETTLE + extra)) for extra in
            ([], ["bed.medium=vacuum"], ["bed.keep_velocities=true"])}
    assert len(keys) == 3 and bedmod.sample_key(base) in keys


def test_a_bed_settled_in_vacuum_is_one_settled_without_drag():
    vacuum = _bed("bed.medium=vacuum")
    nodrag = _bed("drag.law=none")  # the scene's drag law switched off instead: the same settling physics
    air = _bed()
    np.testing.assert_array_equal(vacuum.x, nodrag.x)
    np.testing.assert_array_equal(vacuum.z, nodrag.z)
    assert not np.array_equal(vacuum.z, air.z)  # the drag of still air changes how the grains settle


def test_kept_velocities_are_the_settled_ones_below_the_rest_speed():
    kept = _bed("bed.keep_velocities=true")
    rest = _bed()
    np.testing.assert_array_equal(kept.x, rest.x)  # the same settling, only the start velocities differ
    assert np.all(rest.vx == 0) and np.all(rest.vz == 0) and np.all(rest.omega == 0)
    speed = np.hypot(kept.vx, kept.vz)[~kept.fixed]
    assert 0 < speed.max() < 1e-3  # at rest by bed.rest_speed = 1 mm/s, but not exactly still
    assert np.all(kept.vx[kept.fixed] == 0)
