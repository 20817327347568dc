"""saltation-fixed-top-flow: the Dirichlet top in the semi-implicit scheme, its steady states, a coupled run."""

import math

import numpy as np
import pytest
from saltation import load_scene
from saltation import build_simulation
from saltation.scene import registry
from saltation.laws.flow import MixingLengthFlow, shear_stress
from saltation.laws.mixing import Duran2012MixingLength
from scipy.optimize import brentq

from saltation_fixed_top_flow import FixedTopFlow, fixed_top_kernel

RHO_F, NU = 1.225, 1.4e-5
EPS = np.finfo(float).eps
MIX = Duran2012MixingLength()


def particle_free_profile(n, dz, u_star, j_wall=0):
    """The particle-free steady wind of the discrete scheme, computed here from the equations of
    docs/physics.md (App. A), not with saltation's ``steady_profile``; returns (u, l) on the full and
    half nodes.

    Without grains Eq. 6 is steady when tau is the same on every half node, and the top condition
    makes it rho_f u_*^2: nu s + l^2 s^2 = u_*^2 for s = (u_{j+1} - u_j)/dz, whose positive root is
    s = 2 u_*^2 / (nu + sqrt(nu^2 + 4 l^2 u_*^2)). The mixing length on half node j+1/2 depends only on
    l_{j-1/2} and u_j below it (Eq. 13 at z = dz/2, then the implicit march (A3) with the steady kappa,
    solved per cell with scipy's brentq), so a single upward sweep gives l and u together. u = 0 at
    and below the wall node ``j_wall``; where u_j = 0 the march's root is l_{j-1/2} itself (no growth).
    """
    kappa, rc, r_vd = MIX.kappa, MIX.rc, MIX.r_vd
    u = np.zeros(n + 1)
    l = np.zeros(n)
    z = 0.5 * dz
    l[0] = kappa * z * -math.expm1(-z * u_star / (r_vd * NU))
    kdz = kappa * dz
    for j in range(n):
        if j > 0:
            lp, c = l[j - 1], max(u[j], 0.0) / (2.0 * NU * rc)

            def g(L):
                return L - lp + kdz * math.expm1(-math.sqrt(c * (lp + L)))

            hi = lp + kdz  # g(lp) <= 0 <= g(hi): the root lies between
            l[j] = lp if c == 0.0 else (hi if g(hi) <= 0.0 else brentq(g, lp, hi, xtol=1e-300, rtol=4 * EPS))
        if j >= j_wall:
            u[j + 1] = u[j] + dz * 2.0 * u_star**2 / (NU + math.sqrt(NU**2 + 4.0 * (l[j] * u_star) ** 2))
    return u, l


def integrate(model, u, l, u_star, dz, dt, steps, steady, Fd=None):
    """Flow steps of ``model``'s kernel, each followed by the mixing-length march (as the engine does);
    returns u, l and the top speed after every step."""
    fp = model.kernel_parameters(RHO_F, NU, u_star, dz)
    mp = MIX.parameters()
    n = len(u) - 1
    Fd = np.zeros(n + 1) if Fd is None else Fd
    beta = np.zeros(n + 1)
    work = np.zeros((4, n + 1))
    tops = np.empty(steps)
    for k in range(steps):
        type(model).kernel(fp, u, l, Fd, beta, dt, work)
        Duran2012MixingLength.kernel(mp, u, l, dz, NU, u_star, steady)
        tops[k] = u[-1]
    return u, l, tops


def test_registered_through_its_entry_point():
    impl = registry.implementations("flow_models")["fixed-top"]
    assert len(impl) == 1 and impl[0].cls is FixedTopFlow
    assert impl[0].origin.startswith("saltation-fixed-top-flow ") and impl[0].origin.endswith("(entry point)")
    s = load_scene(overrides=["flow.model=fixed-top", "flow.top_speed=36 km/h"])
    assert isinstance(s.laws["flow"], FixedTopFlow) and s.laws["flow"].top_speed == pytest.approx(10.0)


def test_one_step_solves_the_tridiagonal_system_with_the_dirichlet_top():
    """(F1)-(F2) assembled as a dense matrix and solved by numpy: the kernel's Thomas sweep agrees."""
    rng = np.random.default_rng(3)
    n, dz, dt = 60, 1e-3, 2e-3
    u0 = np.concatenate([[0.0], np.cumsum(rng.uniform(0.05, 0.3, n))])
    l = np.linspace(1e-5, 0.02, n)
    Fd, beta = rng.uniform(0, 4, n + 1), rng.uniform(0, 20, n + 1)
    top = 9.5
    p = FixedTopFlow(top_speed=top).kernel_parameters(RHO_F, NU, 0.4, dz)
    u = u0.copy()
    fixed_top_kernel(p, u, l, Fd, beta, dt, np.zeros((4, n + 1)))
    K = NU + l**2 * np.abs(np.diff(u0)) / dz  # eddy viscosity on the half nodes, lagged
    A = np.zeros((n - 1, n - 1))
    rhs = u0[1:n] - dt * Fd[1:n] / RHO_F
    lam = dt / dz**2
    for j in range(1, n):
        i = j - 1
        A[i, i] = 1 + lam * (K[j - 1] + K[j]) + dt * beta[j] / RHO_F
        if j > 1:
            A[i, i - 1] = -lam * K[j - 1]
        if j < n - 1:
            A[i, i + 1] = -lam * K[j]
        else:
            rhs[i] += lam * K[j] * top
    assert u[-1] == top and u[0] == 0.0
    assert np.allclose(u[1:n], np.linalg.solve(A, rhs), rtol=1e-12, atol=0)


@pytest.mark.parametrize("u_star", [0.25, 0.45])
def test_steady_state_without_grains_has_the_top_speed_and_constant_stress(u_star):
    """From 60 % of the steady wind, 100 s of flow in 5 ms steps: u(Lz) = U_top at every step (exactly),
    and, with U_top from the particle-free profile for u_* (the default of top_speed), the wind
    converges to that profile (to 1e-9 relative; the last steps change it by < 1e-10 m/s). The stress,
    a difference of u over one cell divided by dz, is then constant with height to 1e-6 and equals
    rho_f u_*^2. The profile is the one computed in this file (particle_free_profile)."""
    n, dz = 1000, 2e-4
    u_ref, l = particle_free_profile(n, dz, u_star)
    model = FixedTopFlow(top_speed=float(u_ref[-1]))
    u, l, tops = integrate(model, 0.6 * u_ref, l.copy(), u_star, dz, 5e-3, 20000, steady=True)
    assert np.all(tops == u_ref[-1])
    tau = shear_stress(u, l, dz, RHO_F, NU)
    assert np.ptp(tau) < 1e-6 * tau.mean()
    assert tau.mean() == pytest.approx(RHO_F * u_star**2, rel=1e-6)
    assert np.allclose(u, u_ref, rtol=1e-9, atol=1e-12)


def test_a_given_top_speed_fixes_the_stress_of_the_matching_log_profile():
    """top_speed = 10 m/s: the steady stress is rho_f u'^2, u' the shear velocity whose particle-free
    profile reaches 10 m/s at Lz (brentq on particle_free_profile, written in this file independently
    of saltation's steady_profile; tolerances as above). The scene's u_* still sets the wall value of
    the mixing length (Eq. 13): with u_* = 0.3 m/s instead of u' = 0.40 m/s there, the stress differs
    by about 1 %."""
    n, dz, U = 1000, 2e-4, 10.0
    u_prime = brentq(lambda us: particle_free_profile(n, dz, us)[0][-1] - U, 0.1, 1.0, xtol=1e-14)
    u_start, l_start = particle_free_profile(n, dz, 0.3)  # a different wind to start from
    for u_star, tol in ((u_prime, 1e-6), (0.3, 0.02)):
        u, l, tops = integrate(FixedTopFlow(top_speed=U), u_start.copy(), l_start.copy(), u_star, dz, 5e-3,
                               20000, steady=True)
        assert np.all(tops == U)
        tau = shear_stress(u, l, dz, RHO_F, NU)
        assert np.ptp(tau) < 1e-6 * tau.mean()
        assert tau.mean() == pytest.approx(RHO_F * u_prime**2, rel=tol)
    assert abs(tau.mean() / (RHO_F * u_prime**2) - 1) > 1e-3  # the wall value does matter


def test_transient_mixing_length_keeps_the_top_and_lowers_the_stress():
    """The engine marches l with kappa_transient = 0.40 (steady profile: 0.41). Holding the top speed of
    the 0.41 profile, the steady stress is still constant, and lower: between the pure log-layer
    estimate (0.40/0.41)^2 = 0.952 (a log layer of fixed speed difference carries a stress ~ kappa^2)
    and 0.99, since the wall value (Eq. 13) keeps kappa = 0.41 (measured 0.967)."""
    u_star, n, dz = 0.4, 1000, 2e-4
    u_ref, l_ref = particle_free_profile(n, dz, u_star)
    l = l_ref.copy()
    u, l, tops = integrate(FixedTopFlow(), u_ref.copy(), l.copy(), u_star, dz, 5e-3, 20000, steady=False)
    assert np.all(tops == u_ref[-1])  # top_speed = 0: the initial top speed is held
    tau = shear_stress(u, l, dz, RHO_F, NU)
    assert np.ptp(tau) < 1e-6 * tau.mean()
    assert (0.40 / 0.41) ** 2 < tau.mean() / (RHO_F * u_star**2) < 0.99
    # the paper's model, integrated the same way, keeps the stress and lets the top speed change instead
    u2, l2, tops2 = integrate(MixingLengthFlow(), u_ref.copy(), l_ref.copy(), u_star, dz, 5e-3, 20000, steady=False)
    assert shear_stress(u2, l2, dz, RHO_F, NU).mean() == pytest.approx(RHO_F * u_star**2, rel=1e-6)
    assert tops2[-1] > u_ref[-1] * 1.01  # measured 1.9 %


def test_short_coupled_run_by_registered_name():
    """40 grains on a settled bed under the wind (Theta = 0.06), flow.model = "fixed-top" with the default
    top_speed, 5 ms: the top speed is the particle-free profile's for u_* over the bed surface and does
    not move by one bit through the spin-up (grains held) and the coupled run; the grains' drag makes
    the layer carry more stress than rho_f u_*^2 to hold it."""
    s = load_scene(overrides=["flow.model=fixed-top", "grains.count=40", "bed.fixed_count=20",
                              "domain.length=5 mm", "bed.placement_height=8 mm", "flow.shields=0.06",
                              "run.duration=5 ms", "run.progress=false", "bed.cache=false",
                              "output.snapshot_interval=1 ms", "output.profile_interval=0.5 ms",
                              'output.windows.steady=["2 ms", "end"]', "bed.min_settle_time=0.05 s",
                              "bed.max_settle_time=2 s"])
    sim = build_simulation(s)
    assert sim.module.flow_kernel is fixed_top_kernel and sim.module.CACHEABLE
    j_wall = int(round(sim.z_bed / sim.dz))
    assert abs(j_wall * sim.dz - sim.z_bed) < 1e-9 * sim.dz  # z_b is a node (bed_surface)
    assert s.si["fluid.viscosity"] == NU and sim.coupler.mixing_length == MIX  # the constants particle_free_profile uses
    u_free, _ = particle_free_profile(sim.nz, sim.dz, sim.u_star, j_wall)
    top = sim.u_initial[-1]
    # the two computations of the same discrete profile differ by round-off, summed over 1000 cells (measured
    # 2e-15) and by saltation's fixed-point stop (change < 1e-13): 1e-12
    assert top == pytest.approx(u_free[-1], rel=1e-12, abs=0)
    tau_top = shear_stress(sim.u, sim.l, sim.dz, RHO_F, NU)[-1]
    assert tau_top > 1.05 * RHO_F * sim.u_star**2  # measured 1.18
    ds = sim.run()
    assert sim.step == sim.total_steps and np.all(np.isfinite(sim.G)) and np.all(np.isfinite(sim.u))
    wind = ds["wind_speed"].values
    records = 1 + sim.total_steps // max(1, round(0.5e-3 / sim.dt))  # the start, then every 0.5 ms (whole steps)
    assert wind.shape[0] == records >= 10 and np.all(wind[:, -1] == top)
    assert np.max(np.abs(wind[-1] - wind[0])) > 0  # the wind below does evolve
    assert load_scene(text=ds.attrs["scene"]).tree["flow"]["model"] == "fixed-top"
