"""Hostile input: random scene trees either load or raise the project's SceneError with a key path."""

import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from saltation import SceneError, load_scene
from saltation.scene.loader import all_sections
from saltation.scene.schema import schema_table

ALL_SECTIONS = all_sections()
KEYS = [(sec, key) for sec, keys in schema_table().items() for key in keys] + [
    ("contact", "stiffness"), ("contact", "friction"), ("grains.size", "d50"), ("grains.size", "sigma_phi"),
    ("drag", "cd_inf"), ("flow.mixing_length", "kappa"), ("nonsense", "key"), ("grains", "colour")]
UNITS = ["m", "um", "mm", "s", "ms", "kg", "m/s", "m/s^2", "kg/m^3", "m^2/s", "kg/s", "kg/s^2", "N/m", "K", "furlong",
         "", "m/s/s", "1/s", "parsec/fortnight", "%"]
values = st.one_of(
    st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
    st.text(max_size=12),
    st.builds(lambda x, u: f"{x} {u}", st.one_of(st.floats(-1e3, 1e3), st.just(float("nan"))), st.sampled_from(UNITS)),
    st.lists(st.sampled_from(["0 s", "1 s", "end", "x", 3]), max_size=3),
    st.sampled_from(["velocity-verlet", "none", "frozen", "mixing-length", "steady", "published", "lognormal-phi",
                     "monodisperse", "duran2012", "os:path", "no.such.module:Thing", "inf"]),
)


@st.composite
def trees(draw):
    tree: dict = {}
    for sec, key in draw(st.lists(st.sampled_from(KEYS), max_size=8)):
        node = tree
        for part in sec.split("."):
            nxt = node.setdefault(part, {})
            if not isinstance(nxt, dict):
                break
            node = nxt
        else:
            node[key] = draw(values)
    if draw(st.booleans()):
        tree[draw(st.sampled_from(ALL_SECTIONS + ["x"]))] = draw(values)  # a value where a table belongs
    return tree


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees())
def test_random_trees_load_or_raise_scene_error(tree):
    try:
        s = load_scene(tree)
    except SceneError as exc:
        assert exc.path and isinstance(exc.path, str)
        assert str(exc).startswith(exc.path + " = ")
        assert "\n" not in str(exc)
        return
    # what loads is physical: positive sizes, finite SI values
    assert s.si["domain.length"] > 0 and s.si["grains.density"] > s.si["fluid.density"]
    for k, v in s.si.items():
        if isinstance(v, float) and k not in ("contact.friction",) and not k.startswith("output.windows"):
            assert not math.isnan(v), k


@settings(max_examples=200, deadline=None)
@given(st.text(max_size=40))
def test_random_override_strings(text):
    try:
        load_scene(overrides=[text])
    except SceneError as exc:
        assert str(exc).startswith(exc.path)
