"""The turbulence model in the engine: named in a scene, compiled in only when named, its random stream independent
of the grain order and the thread count, bit-for-bit resumable, and the wind losing what the fluctuating drag
gives the grains (docs/architecture.md, "Optional kernel slots"; docs/physics.md, section 26)."""

import inspect
import math

import attrs
import numpy as np
import pytest

from saltation import build_simulation, load_scene
from saltation.application.compose import coupler_for
from saltation.campaign.spec import member_digest
from saltation.core.errors import SceneError
from saltation.kernels import codegen, layout, turbulence_loops
from saltation.kernels.params import SimParams
from saltation.laws.flow import steady_profile
from saltation.laws.base import StepEnvironment
from saltation.laws.mixing import Duran2012MixingLength
from saltation.laws.turbulence import LangevinTurbulence, NoTurbulence
from saltation.scene import registry
from saltation.scene.loader import Scene

from conftest import grains, scene

ON = "flow.turbulence=langevin"
#: explicit grains in the air over the floor, a dynamic wind started from the particle-free profile
BASE = ["run.progress=false", "bed.cache=false", "flow.shields=0.05", "flow.initial.mode=published",
        "flow.initial.spinup_steps=10", "run.overlap_action=count"]


@attrs.frozen
class QuietLangevin(LangevinTurbulence):
    """A plugin's turbulence model (named by import path): the built-in one with weaker vertical eddies."""

    name = ""
    sigma_w: float = 1.0


def airborne(n=60, seed=0):
    """Grains of 150-250 um at rest between 1 and 5 cm, in 25 columns 1 mm apart, apart from each other."""
    rng = np.random.default_rng(seed)
    k = rng.permutation(n)
    rows = -(-n // 25)
    gap = 0.04 / rows
    x = (k % 25 + 0.5) * 1e-3
    z = 0.01 + (k // 25 + 0.5) * gap + rng.uniform(-0.3, 0.3, n) * gap
    return grains(x, z, rng.uniform(150e-6, 250e-6, n))


def simulation(*overrides, g=None, **kw):
    return build_simulation(scene(*BASE, *overrides), grains=airborne() if g is None else g, observers=[],
                            progress=False, **kw)


# -- compiled in only when named ---------------------------------------------------------------------

@pytest.mark.parametrize("threads", [1, 2])
def test_a_scene_without_the_option_builds_the_same_step_as_before_it_existed(threads):
    default = coupler_for(scene(), threads).composition()
    none = coupler_for(scene("flow.turbulence=none"), threads).composition()
    # a Composition made as before the option existed: the four kernel slots, no turbulence slot at all
    before = codegen.Composition(tuple((s, k) for s, k in default.kernels if s in codegen.required_slots()),
                                 default.stages, default.flags, layout.GrainLayout(), default.fused)
    assert [s for s, _ in default.kernels] == codegen.required_slots()
    assert default.params() == ("sp", "cp", "dp", "fp", "mp")  # no parameter array of the empty slot either
    src = codegen.generate_source(default)[0]
    for comp in (none, before):
        assert codegen.generate_source(comp)[0] == src
        assert codegen.composition_key(comp) == codegen.composition_key(default)
    # none of the option's code, rows or modules is in it, nor in its key
    for name in ("TURBULENCE", "turbulence_update", "turbulence_loops", "gaussian_pair", "stream_key",
                 "turbulence_kernel", "fluctuation"):
        assert name not in src, name
    template = codegen.set_flags(inspect.getsource(codegen.loops), {**dict(default.flags), "CACHE": True})
    assert src.startswith(template) and src[len(template):].startswith("\n\n# ---- composition ----")
    kernel_mods = [codegen._kernel_module(k) for _, k in default.kernels]
    closure = codegen.source_closure(codegen.loops, *kernel_mods)
    assert not any("turbulence" in name or name.endswith(".rng") for name in closure)
    # naming the law gives another step, whose key covers the appended module
    on = coupler_for(scene(ON), threads).composition()
    on_src = codegen.generate_source(on)[0]
    assert "# ---- saltation.kernels.turbulence_loops (optional slot) ----" in on_src
    assert "from saltation.kernels.loops import" not in on_src  # the template block is left out
    assert codegen.composition_key(on) != codegen.composition_key(default)
    assert on.layout.nrows == layout.NROWS + len(LangevinTurbulence.grain_state)


def test_the_key_of_a_step_with_the_law_changes_with_its_loops(monkeypatch):
    comp = coupler_for(scene(ON)).composition()
    key = codegen.composition_key(comp)
    default_key = codegen.composition_key(coupler_for(scene()).composition())
    real = inspect.getsource

    def edited(obj):
        text = real(obj)
        return text + "\n# an edit\n" if obj is turbulence_loops else text

    monkeypatch.setattr(codegen.inspect, "getsource", edited)
    assert codegen.composition_key(comp) != key
    assert codegen.composition_key(coupler_for(scene()).composition()) == default_key


# -- named in the scene -------------------------------------------------------------------------------

def test_the_scene_names_the_model_and_its_parameters():
    default = load_scene()
    assert default.tree["flow"]["turbulence"] == {"model": "none"}
    assert isinstance(default.laws["turbulence"], NoTurbulence)
    short = load_scene(text='[flow]\nturbulence = "langevin"\n')
    table = load_scene(text='[flow.turbulence]\nmodel = "langevin"\nseed = 3\nschmidt = 0.8\n')
    assert isinstance(short.laws["turbulence"], LangevinTurbulence) and short.laws["turbulence"].seed == 0
    assert table.laws["turbulence"] == LangevinTurbulence(seed=3, schmidt=0.8)
    assert load_scene({"flow": {"turbulence": "langevin"}}).laws["turbulence"] == LangevinTurbulence()
    both = load_scene(overrides=[ON, "flow.turbulence.seed=2"])
    assert both.laws["turbulence"].seed == 2 and both.si["flow.turbulence.seed"] == 2
    # the resolved tree names the model and every parameter, and loads again to the same scene
    again = load_scene(text=both.to_toml())
    assert again.laws["turbulence"] == both.laws["turbulence"] and again.tree == both.tree
    # switching the model drops the old one's parameters, as for every law section
    assert load_scene(text=table.to_toml(), overrides=["flow.turbulence=none"]).tree["flow"]["turbulence"] \
        == {"model": "none"}
    with pytest.raises(SceneError, match="flow.turbulence.schmidt"):
        load_scene(overrides=["flow.turbulence.schmidt=0.8"])  # not a parameter of "none"
    with pytest.raises(SceneError, match="flow.turbulence.model"):
        load_scene(overrides=["flow.turbulence=eddies"])
    plugin = load_scene(overrides=[f"flow.turbulence={__name__}:QuietLangevin"])
    assert plugin.laws["turbulence"].sigma_w == 1.0
    assert registry.resolve("turbulence_models", "langevin", "flow.turbulence") is LangevinTurbulence


def test_a_campaign_member_without_the_option_keeps_its_digest():
    s = load_scene(overrides=["flow.shields=0.03"])
    tree = s.to_dict()
    del tree["flow"]["turbulence"]  # the tree as it was before the section existed
    assert member_digest(s) == member_digest(Scene(tree, s.si, s.laws, s.base_dir))
    assert member_digest(load_scene(overrides=["flow.shields=0.03", ON])) != member_digest(s)


# -- in the engine ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def resumed():
    """A run with the law, checkpointed at an odd step (inside a flow interval), resumed and compared."""
    a = simulation(ON)
    a.advance(1234)
    saved = a.state_arrays()
    a.advance(1500)
    b = build_simulation(scene(*BASE, ON), resume=saved, observers=[], progress=False)
    b.advance(1500)
    return a, b


def test_a_checkpointed_run_with_the_law_resumes_bit_for_bit(resumed):
    a, b = resumed
    m = a.module
    assert np.any(a.G[m.TURBULENCE_W] != 0.0)  # the fluctuations are on
    np.testing.assert_array_equal(a.G, b.G)
    np.testing.assert_array_equal(a.state.u, b.state.u)
    np.testing.assert_array_equal(a.state.l, b.state.l)
    # the same scene twice: the same bits; another grains.seed or law seed: other fluctuations
    c = simulation(ON)
    c.advance(2734)
    np.testing.assert_array_equal(c.G, a.G)
    reference = fluctuations_after(20, ON)
    for other in ("grains.seed=2", "flow.turbulence.seed=1"):
        assert not np.any(fluctuations_after(20, ON, other) == reference), other


def fluctuations_after(steps, *overrides):
    s = simulation(*overrides)
    s.advance(steps)
    return s.user_rows([s.module.TURBULENCE_W])[0]


def column_state(n=400, seed=4):
    """A prepared state for a direct call of the update: grains at heights 0.5 mm .. 6 cm (some inside a 'bed'
    where the wind is zero), the particle-free wind over a wall at z = 2 mm, the user's order shuffled."""
    rng = np.random.default_rng(seed)
    z = rng.uniform(5e-4, 0.06, n)
    g = grains(rng.uniform(0, 0.025, n), z, rng.uniform(100e-6, 300e-6, n), vx=rng.normal(0, 1, n),
               vz=rng.normal(0, 0.3, n))
    s = scene(*BASE, ON)
    coupler = coupler_for(s, 1)
    G = g.pack(2650.0, coupler.layout)
    nz, dz = 1000, 2e-4
    u, l = steady_profile(nz, dz, 2e-3, s.shear_velocity, 1.4e-5, Duran2012MixingLength())
    sp = SimParams(dt=1e-5, dz=dz, nz=nz, ztop=nz * dz, ustar=s.shear_velocity).pack()
    arrays = dict(zip(coupler.composition().params()[1:],
                      coupler.parameter_arrays(StepEnvironment(1.225, 1.4e-5, s.shear_velocity, dz, seed=5))))
    return s, G, u, l, sp, arrays["dp"], arrays["tp"]


def test_a_grain_gets_the_same_fluctuation_whatever_the_grain_order_and_the_thread_count():
    s, G, u, l, sp, dp, tp = column_state()
    serial = coupler_for(s, 1).build()
    parallel = coupler_for(s, 2).build()  # only the update is compiled here, not the whole step
    assert parallel.turbulence_update.targetoptions.get("parallel") is True
    nm = G.shape[1]
    perm = np.random.default_rng(1).permutation(nm)
    runs = []
    for module, order in ((serial, np.arange(nm)), (serial, perm), (parallel, perm)):
        Gk = G[:, order].copy()
        for step in (0, 10, 20):
            module.turbulence_update(Gk, nm, u, l, sp, dp, tp, step, 1e-4)
        out = np.empty_like(Gk)
        out[:, Gk[layout.ID].astype(int)] = Gk  # back to the user's order
        runs.append(out)
    np.testing.assert_array_equal(runs[1], runs[0])
    np.testing.assert_array_equal(runs[2], runs[0])
    m = serial
    w = runs[0][m.TURBULENCE_W]
    z = runs[0][layout.Z]
    bed = z < 2e-3 - 1e-4  # below the half node under the wall at 2 mm: no wind difference, no eddy stress
    assert bed.sum() > 5 and np.all(w[bed] == 0.0) and np.all(runs[0][m.TURBULENCE_WN][bed] == 0.0)
    assert np.all(w[z > 3e-3] != 0.0)  # above it, every grain


def test_the_fluctuations_the_drag_sees_have_the_model_variances():
    """Grains in the log layer of the engine's wind, started with the wind (so that their drag disturbs it little),
    no gravity: the fluctuations in their rows have the variances (c_u ul)^2 and (c_w ul)^2 of Eq. T1, ul the engine's
    wind's difference across the mixing length at each grain (at most u_*), from the first update on (Eq. T8),
    within 4 standard errors (samples one horizontal Lagrangian time apart, so nearly independent)."""
    sim = simulation(ON, "domain.gravity=0 m/s^2", "flow.shear_velocity=0.5 m/s", g=airborne(600, 3))
    m = sim.module
    z = sim.G[layout.Z, :sim.nm]
    sim.G[layout.VX, :sim.nm] = np.interp(z, sim.z, sim.state.u)
    law = LangevinTurbulence()
    t_u = (law.sigma_u / law.sigma_w) ** 2 * law.lagrangian_time(0.03, sim.u_star)
    every = max(1, int(round(t_u / sim.dt)))
    zh = (np.arange(sim.nz) + 0.5) * sim.dz
    su, sw, scale = [], [], []
    for k in range(4):
        sim.advance(every if k else 11)  # the first sample right after the first updates
        z = sim.G[layout.Z, :sim.nm]
        # Eq. T1: the wind's difference across the mixing length on the half nodes, linear between them, capped
        l = sim.state.l
        lo, hi = np.maximum(zh - l / 2, 0.0), zh + l / 2
        half = np.abs(np.interp(hi, sim.z, sim.state.u) - np.interp(lo, sim.z, sim.state.u)) * l / (hi - lo)
        ul = np.minimum(np.interp(z, zh, half), sim.u_star)
        su.extend(sim.G[m.TURBULENCE_U, :sim.nm] / (law.sigma_u * ul))
        sw.extend(sim.G[m.TURBULENCE_W, :sim.nm] / (law.sigma_w * ul))
        scale.extend(ul / sim.u_star)
    assert min(scale) > law.cutoff and np.median(scale) > 0.7  # mostly the log layer (the grains' drag disturbs it)
    for values in (np.array(su), np.array(sw)):
        ratio = np.mean(values**2)
        assert abs(ratio - 1.0) < 4.0 * math.sqrt(2.0 / values.size), ratio


def test_the_wind_loses_what_the_fluctuating_drag_gives_the_grains():
    """Eq. 9-12 with the fluctuation: over one flow step (flow.update_interval = 10 DEM steps) the drag the grains
    feel, with u' and w' in the slip, is recorded (row FDA) and deposited, so the momentum per unit area the wind
    loses, dt sum_j F_j dz (Eq. 10), is the grains' sum_i m_i dv_x,i / (Lx d_i), to round-off. Grains in free
    flight (no gravity, apart), so the drag is their only horizontal force."""
    g = airborne(40, 8)
    g.d[:] = 200e-6  # one size: a contact, should one happen, cancels in the sum below
    sims = {}
    for label, extra in (("on", [ON]), ("off", [])):
        sim = simulation("domain.gravity=0 m/s^2", "flow.shear_velocity=0.5 m/s", "flow.update_interval=10", *extra,
                         g=g.copy())
        sim.advance(201)  # steps 0 .. 200: the flow update of step 200 has deposited and reset the drag record
        v0 = sim.G[layout.VX, :sim.nm].copy()
        sim.advance(10)  # steps 201 .. 210: the update of step 210 deposits their drag
        gained = np.sum(sim.G[layout.M, :sim.nm] * (sim.G[layout.VX, :sim.nm] - v0) / sim.G[layout.D, :sim.nm])
        gained /= sim.params.lx
        lost = sim.dt * np.sum(sim.state.Fx) * sim.dz
        assert lost == pytest.approx(gained, rel=1e-9)
        sims[label] = gained
        if label == "on":
            assert np.any(sim.G[sim.module.TURBULENCE_U, :sim.nm] != 0.0)
    assert sims["on"] != pytest.approx(sims["off"], rel=1e-3)  # the fluctuations changed the drag
