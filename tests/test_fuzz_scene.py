"""Hostile input: random scene trees either load or raise the project's SceneError with a key path; a
sample of those that load builds a simulation of a few grains and steps it, keeping the invariants of the
state (docs/testing.md).

The stepping runs in one worker process with ``NUMBA_DISABLE_JIT=1`` (this file run as a script): the random
trees name many compositions (flow model, drag law, rotation, floor, integrator), each of which would
otherwise be compiled, about a minute each; interpreted, a build and 50 steps of a dozen grains take a
fraction of a second.
"""

import json
import math
import os
import select
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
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


# -- building and stepping the scenes that load -------------------------------------------------------------

STEPS = 50  # a few steps (at least one flow update at the default flow.update_interval = 10)
#: How long the test waits for the worker's answer to one scene [s]
ANSWER_DEADLINE_S = 120
#: The longest domain the random scenes are stepped in [m]: the neighbour grid has a column per largest grain and
#: skin along x, and its loops are interpreted here (an 882 m domain of 250 um grains: 2.5 million columns, 3e8
#: cells, gigabytes and hours); the paper's domain is 2.5 cm
LONGEST_STEPPED_DOMAIN_M = 1.0


def _step_scene(request):
    """In the worker: the scene of ``request["tree"]`` with ``request["count"]`` mobile grains (a few fixed),
    placed at random close together with random velocities and spins, one of them above the others moving
    across x = Lx, stepped ``STEPS`` steps. Returns what the test checks (arrays as lists, user order)."""
    from saltation import SimulationError, build_simulation
    from saltation.application.bed import sample_diameters, unsettled_sample
    from saltation.kernels import loops
    from saltation.kernels.state import in_user_order

    tree, count = request["tree"], int(request["count"])
    rng = np.random.default_rng(request["seed"])
    tiny = [f"grains.count={count}", "run.progress=false", "bed.cache=false"]
    try:
        first = load_scene(tree, overrides=tiny)
        si = first.si
        Lx, dfix = si["domain.length"], si["bed.fixed_diameter"]
        nfix = int(min(4, Lx // dfix)) if dfix > 0 else 0
        tiny.append(f"bed.fixed_count={nfix}")
        d = sample_diameters(load_scene(tree, overrides=tiny))
        # a placement region a few grains high: the grains start close together
        low = 0.5 * dfix if nfix else 0.0
        for height in (low + 3.0 * count * d.max(), low + 30.0 * count * d.max(), None):
            extra = [] if height is None else [f"bed.placement_height={height!r} m"]
            try:
                scene = load_scene(tree, overrides=tiny + extra)
                g = unsettled_sample(scene)
                break
            except SceneError:
                if height is None:
                    raise
        n = g.count
        mobile = ~g.fixed
        v = float(request["speed"])
        g.vx[mobile] = rng.uniform(-v, v, mobile.sum())
        g.vz[mobile] = rng.uniform(-v, v, mobile.sum())
        g.omega[mobile] = rng.uniform(-1e3, 1e3, mobile.sum())
        # grain 0 above all the others, close to x = Lx and moving towards it
        top = float(np.max(g.z + 0.5 * g.d))
        g.z[0] = top + g.d[0]
        g.vx[0] = max(v, 0.1)
        sim = build_simulation(scene, grains=g, observers=[], prepare_flow=False, progress=False)
        if sim.nz > 0:
            sim.u[:] = np.linspace(0.0, 10.0, sim.nz + 1)  # some wind, so that the drag acts
        g.x[0] = Lx - 0.5 * STEPS * sim.dt * g.vx[0]  # crosses x = Lx halfway through the steps
        sim = build_simulation(scene, grains=g, observers=[], prepare_flow=False, progress=False)
        if sim.nz > 0:
            sim.u[:] = np.linspace(0.0, 10.0, sim.nz + 1)
    except SceneError as exc:
        return {"status": "refused", "error": str(exc)}
    rows = [loops.X, loops.Z, loops.D, loops.VX, loops.VZ, loops.OM, loops.M]
    before = in_user_order(sim.G)[rows]
    try:
        sim.advance(STEPS)
    except SimulationError as exc:
        return {"status": "stopped", "error": str(exc)}
    after = in_user_order(sim.G)[rows]
    return {"status": "ran", "before": before.tolist(), "after": after.tolist(), "n": n, "nm": int(mobile.sum()),
            "Lx": Lx, "floor": bool(scene.tree["contact"]["floor"]), "max_speed": scene.si["run.max_speed"],
            "density": scene.si["grains.density"], "elapsed": sim.time, "dt": sim.dt, "steps": sim.step}


def _worker():
    """Answer one JSON request per line of stdin with one JSON line (an unexpected exception: its traceback)."""
    import traceback

    for line in sys.stdin:
        try:
            answer = _step_scene(json.loads(line))
        except Exception:  # noqa: BLE001 - reported to the test, which fails on it
            answer = {"status": "crashed", "error": traceback.format_exc()}
        sys.stdout.write(json.dumps(answer) + "\n")
        sys.stdout.flush()


@pytest.fixture(scope="module")
def stepper():
    """A function that sends a request to the interpreted worker and returns its answer."""
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    worker = subprocess.Popen([sys.executable, __file__, "--worker"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              text=True, env=env)

    def ask(tree, count=6, speed=0.5, seed=0):
        worker.stdin.write(json.dumps({"tree": tree, "count": count, "speed": speed, "seed": seed}) + "\n")
        worker.stdin.flush()
        # a deadline: an interpreted build and 50 steps of a few grains take well under a second
        ready, _, _ = select.select([worker.stdout], [], [], ANSWER_DEADLINE_S)
        if not ready:
            worker.kill()
            pytest.fail(f"the worker gave no answer within {ANSWER_DEADLINE_S} s for the tree {tree!r} "
                        f"({count} grains)")
        line = worker.stdout.readline()
        assert line, "the worker died"
        return json.loads(line)

    yield ask
    worker.stdin.close()
    worker.wait(timeout=60)


def check_invariants(r):
    """What every run keeps, whatever its scene (docs/physics.md, Sec. 2; the run's health checks)."""
    X, Z, D, VX, VZ, OM, M = range(7)
    b, a = np.array(r["before"]), np.array(r["after"])
    n, nm, Lx = r["n"], r["nm"], r["Lx"]
    assert b.shape == a.shape == (7, n)
    assert r["steps"] == STEPS and r["elapsed"] == pytest.approx(STEPS * r["dt"], rel=1e-12)
    assert np.all(np.isfinite(a)), "a non-finite state that the run's health check let through"
    # each grain keeps its size and mass (m = rho pi d^3 / 6 for the mobile ones; the fixed have none moving)
    np.testing.assert_array_equal(a[D], b[D])
    np.testing.assert_array_equal(a[M], b[M])
    # mass by the formula: the rounding of pi d^3/6 and of the packing, a few eps
    np.testing.assert_allclose(a[M, :nm], r["density"] * math.pi / 6 * a[D, :nm] ** 3, rtol=1e-14)
    # the fixed grains never move
    np.testing.assert_array_equal(a[[X, Z], nm:], b[[X, Z], nm:])
    assert np.all(a[[VX, VZ, OM], nm:] == 0)
    # positions wrapped into [0, Lx)
    assert np.all((a[X] >= 0) & (a[X] < Lx)), a[X]
    # no grain faster than run.max_speed (the run stops first), so none moved further than that allows
    # (minimum image; 1e-9 of Lx for the rounding of the wrapped positions)
    assert np.all(np.hypot(a[VX, :nm], a[VZ, :nm]) <= r["max_speed"])
    dx = (a[X, :nm] - b[X, :nm] + 0.5 * Lx) % Lx - 0.5 * Lx
    assert np.all(np.hypot(dx, a[Z, :nm] - b[Z, :nm]) <= r["max_speed"] * r["elapsed"] + 1e-9 * Lx)
    # grain 0 crossed x = Lx (placed to): it is now near x = 0, not beyond Lx
    assert a[X, 0] < 0.5 * Lx < b[X, 0]
    if r["floor"]:
        assert np.all(a[Z, :nm] > 0), "a grain centre below the floor: the run should have stopped"


@pytest.mark.parametrize("tree", [
    {}, {"flow": {"model": "frozen"}}, {"flow": {"model": "none"}}, {"drag": {"law": "none"}},
    {"grains": {"rotation": False}}, {"contact": {"floor": False}}, {"run": {"integrator": "velocity-verlet"}},
    {"grains": {"size": {"sigma_phi": 0.5}}, "contact": {"friction": math.inf}},
], ids=["default", "frozen", "still-air", "no-drag", "no-rotation", "no-floor", "velocity-verlet", "wide-no-cap"])
def test_tiny_simulations_of_named_compositions_keep_the_invariants(stepper, tree):
    r = stepper(tree, count=8, speed=0.5, seed=1)
    assert r["status"] == "ran", r
    check_invariants(r)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(trees(), st.integers(1, 10), st.floats(0.0, 3.0), st.integers(0, 2**32 - 1))
def test_random_scenes_that_load_step_a_tiny_simulation_keeping_the_invariants(stepper, tree, count, speed, seed):
    """40 scenes that load (about one random tree in ten; the others are left to the test above), each with
    1-10 mobile grains: the run is refused with a SceneError, stops with a SimulationError, or runs and keeps
    the invariants. About 30 s, most of it drawing and loading the trees that do not load."""
    try:
        loaded = load_scene(tree)
    except SceneError:
        assume(False)
    assume(loaded.si["domain.length"] <= LONGEST_STEPPED_DOMAIN_M)
    r = stepper(tree, count=count, speed=speed, seed=seed)
    event(r["status"])
    assert r["status"] in ("ran", "refused", "stopped"), r["error"]
    if r["status"] == "ran":
        check_invariants(r)
    else:
        assert r["error"], "an error without a message"


if __name__ == "__main__" and sys.argv[1:] == ["--worker"]:
    _worker()
