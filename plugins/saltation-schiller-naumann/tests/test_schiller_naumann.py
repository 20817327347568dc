"""saltation-schiller-naumann: the kernel, terminal velocities in the engine, the Stokes limit, a coupled run."""

import math

import numpy as np
import pytest
from saltation import load_scene
from saltation.kernels import loops
from saltation import build_simulation
from saltation.kernels.state import Grains
from saltation.scene import registry
from scipy.optimize import brentq

from saltation_schiller_naumann import SchillerNaumannDrag, schiller_naumann_kernel

RHO_F, NU, G = 1.225, 1.4e-5, 9.81
RHO_QUARTZ = 2650.0
LAW = SchillerNaumannDrag()


def cd_independent(re):
    """Schiller & Naumann (1933) as usually quoted, written out here on its own."""
    return 24.0 / re * (1.0 + 0.15 * re**0.687) if re < 1000.0 else 0.44


def terminal_velocity_independent(d, rho_p=RHO_QUARTZ):
    """Root of (rho_p - rho_f) pi/6 d^3 g = pi/8 rho_f d^2 Cd(v d/nu) v^2 (scipy brentq)."""
    weight = (rho_p - RHO_F) * math.pi / 6 * d**3 * G

    def balance(v):
        return math.pi / 8 * RHO_F * d**2 * cd_independent(v * d / NU) * v * v - weight

    return brentq(balance, 1e-9, 100.0, xtol=1e-15, rtol=1e-14)


def stokes_velocity(d, rho_p=RHO_QUARTZ):
    """Stokes settling speed (rho_p - rho_f) g d^2 / (18 rho_f nu) [m/s]."""
    return (rho_p - RHO_F) * G * d**2 / (18 * RHO_F * NU)


def test_registered_through_its_entry_point():
    impl = registry.implementations("drag_laws")["schiller-naumann"]
    assert len(impl) == 1 and impl[0].cls is SchillerNaumannDrag
    assert impl[0].origin.startswith("saltation-schiller-naumann ") and impl[0].origin.endswith("(entry point)")
    s = load_scene(overrides=["drag.law=schiller-naumann", "drag.re_newton=800"])
    assert isinstance(s.laws["drag"], SchillerNaumannDrag) and s.laws["drag"].re_newton == 800.0


@pytest.mark.parametrize("re", [1e-4, 0.3, 12.0, 240.0, 999.0, 1000.0, 3e4])
def test_kernel_is_eq3_with_schiller_naumann(re):
    d = 250e-6
    w = re * NU / d
    for angle in (0.0, 2.0):
        wx, wz = w * math.cos(angle), w * math.sin(angle)
        fx, fz = schiller_naumann_kernel(LAW.kernel_parameters(RHO_F, NU), wx, wz, d)
        expect = math.pi / 8 * RHO_F * d * d * cd_independent(re) * w
        assert fx == pytest.approx(expect * wx, rel=1e-12, abs=1e-300)
        assert fz == pytest.approx(expect * wz, rel=1e-12, abs=1e-300)
    assert LAW.drag_coefficient(re) == pytest.approx(cd_independent(re), rel=1e-14)


def test_kernel_is_stokes_drag_at_zero_slip():
    d = 100e-6
    fx, _ = schiller_naumann_kernel(LAW.kernel_parameters(RHO_F, NU), 1e-12, 0.0, d)
    assert fx == pytest.approx(3 * math.pi * RHO_F * NU * d * 1e-12, rel=1e-6)
    assert schiller_naumann_kernel(LAW.kernel_parameters(RHO_F, NU), 0.0, 0.0, d) == (0.0, 0.0)


def fall(d, *overrides, rho_p=RHO_QUARTZ):
    """One grain falling in still air (flow.model = none keeps the drag with u = 0) for 12 relaxation
    times v_t/g: its speed [m/s] at the end."""
    scene = load_scene(overrides=["drag.law=schiller-naumann", "flow.model=none", "contact.floor=false",
                                  "run.progress=false", "bed.cache=false", f"grains.density={rho_p} kg/m^3",
                                  *overrides])
    g = Grains(np.array([0.01]), np.array([100.0]), np.array([d]), np.zeros(1), np.zeros(1), np.zeros(1),
               np.zeros(1, bool))
    sim = build_simulation(scene, grains=g, observers=[], prepare_flow=False, progress=False)
    tau = terminal_velocity_independent(d, rho_p) / G
    sim.advance(int(12 * tau / sim.dt))
    assert abs(sim.G[loops.VX, 0]) < 1e-12
    return -sim.G[loops.VZ, 0]


@pytest.mark.parametrize("d", [250e-6, 2e-3])
def test_terminal_velocity_of_quartz_in_air(d):
    """The engine's settling speed equals the independent root of the force balance to 1e-4 (the
    brief's 1 %): the discrete steady state is exact (a kick of zero net force), and after 12
    relaxation times the approach, at a rate of 1 to 2 per v_t/g, has decayed below e^-12. 250 um:
    Re = 35 (Schiller-Naumann branch); 2 mm: Re = 1600 (Cd = 0.44)."""
    vt = terminal_velocity_independent(d)
    re = vt * d / NU
    assert (re < 1000) == (d < 1e-3)
    assert LAW.terminal_velocity(d, RHO_QUARTZ, RHO_F, NU, G) == pytest.approx(vt, rel=1e-10)
    assert fall(d) == pytest.approx(vt, rel=1e-4)
    if d == 250e-6:
        assert vt == pytest.approx(1.94, abs=0.005)  # the figure README.md quotes: 1.94 m/s at Re = 35


def test_stokes_limit_is_recovered_for_small_grains():
    """5 and 10 um grains settle at the Stokes speed times 1/(1 + 0.15 Re^0.687): within 0.5 % of
    Stokes, the deviation falling with d as Re^0.687 ~ d^(3 x 0.687) (halving d: x 0.24).
    The contact damping is switched off so that the contact law of these light grains is not
    overdamped (the time step comes from the contact, which never acts here)."""
    soft = ["contact.normal_damping=0 kg/s", "contact.tangential_damping=0 kg/s"]
    deviation = {}
    for d in (5e-6, 10e-6):
        v = fall(d, *soft)
        vs = stokes_velocity(d)
        assert v == pytest.approx(terminal_velocity_independent(d), rel=1e-4)
        assert v == pytest.approx(vs, rel=5e-3)
        re = v * d / NU
        assert 1 - v / vs == pytest.approx(0.15 * re**0.687, rel=0.02)  # first order in the correction
        deviation[d] = 1 - v / vs
    assert deviation[5e-6] / deviation[10e-6] == pytest.approx(0.5 ** (3 * 0.687), rel=0.02)


def test_short_coupled_run_by_registered_name():
    """A settled bed of 40 grains under the wind (Theta = 0.06) with drag.law = "schiller-naumann", 5 ms:
    the drag each grain feels is Schiller-Naumann's at the interpolated wind, recomputed here."""
    s = load_scene(overrides=["drag.law=schiller-naumann", "grains.count=40", "bed.fixed_count=20",
                              "domain.length=5 mm", "bed.placement_height=8 mm", "flow.shields=0.06",
                              "run.duration=5 ms", "run.progress=false", "bed.cache=false",
                              "output.snapshot_interval=1 ms", "output.profile_interval=1 ms",
                              'output.windows.steady=["2 ms", "end"]', "bed.min_settle_time=0.05 s",
                              "bed.max_settle_time=2 s"])
    sim = build_simulation(s)
    assert sim.module.drag_kernel is schiller_naumann_kernel and sim.module.CACHEABLE
    ds = sim.run()
    assert sim.step == sim.total_steps and np.all(np.isfinite(sim.G)) and np.all(np.isfinite(sim.u))
    sim._initial_forces()  # the forces at the final state (the run ends after a drift and a kick)
    G, n = sim.G, sim.n
    u_at = np.interp(G[loops.Z, :n], sim.z, sim.u)
    inside = (G[loops.Z, :n] > 0) & (G[loops.Z, :n] <= sim.z[-1])
    wx, wz = u_at - G[loops.VX, :n], -G[loops.VZ, :n]
    w = np.hypot(wx, wz)
    cd = np.array([cd_independent(r) if r > 0 else 0.0 for r in w * G[loops.D, :n] / NU])
    fdx = np.where(w > 0, math.pi / 8 * RHO_F * G[loops.D, :n] ** 2 * cd * w * wx, 0.0)
    assert inside.sum() > 30 and np.max(np.abs(fdx)) > 0
    assert np.allclose(G[loops.FDX, :n][inside], fdx[inside], rtol=1e-9, atol=1e-12 * np.max(np.abs(fdx)))
    assert ds.attrs["time_step"] == pytest.approx(sim.dt)
    assert load_scene(text=ds.attrs["scene"]).tree["drag"]["law"] == "schiller-naumann"
