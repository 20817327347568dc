"""Turbulent dispersion (flow.turbulence = "langevin", docs/physics.md section 26) against analytic results.

The particles are driven by the engine's own per-grain update (tests/turbulence_column.py) in a frozen
wind: the model's particle-free profile over a wall (viscous sublayer, buffer layer, log layer) for the
well-mixed test, where sigma_w varies; a log law for the Rouse profile and the eddy diffusivity. Every
tolerance is a multiple of a standard error measured from independent groups of particles (each has its
own random stream), plus, where stated, the model's known departure from the analytic limit.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from saltation.kernels.rng import gaussian_table
from saltation.laws.drag import Duran2012Drag
from saltation.laws.flow import steady_profile
from saltation.laws.mixing import Duran2012MixingLength
from saltation.laws.turbulence import LangevinTurbulence

from turbulence_column import advance, log_law, particles

NU = 1.4e-5
RHO_F = 1.225
KAPPA = 0.41
GROUPS = 8  # particle i belongs to group i % GROUPS: independent replicas for the standard errors
TRACER_D = 1e-6  # a tracer: its drag response time (ns) is far below every time scale here
TRACER_M = 1000.0 * math.pi / 6.0 * TRACER_D**3


def drag_parameters():
    return Duran2012Drag().kernel_parameters(RHO_F, NU)


# -- the random numbers --------------------------------------------------------------------------

def test_the_normals_have_mean_zero_variance_one_and_no_correlation():
    steps = np.arange(0, 4000, 10, dtype=np.int64)  # the steps of the updates (flow.update_interval = 10)
    grains = np.arange(2500.0)
    x = gaussian_table(3.0, 7.0, steps, grains)  # 1e6 pairs
    n = x[..., 0].size
    for c in (0, 1):
        a = x[..., c]
        assert abs(a.mean()) < 4.0 / math.sqrt(n)
        assert abs(a.var() - 1.0) < 4.0 * math.sqrt(2.0 / n)
        lag_step = np.corrcoef(a[1:].ravel(), a[:-1].ravel())[0, 1]  # one grain, successive updates
        lag_grain = np.corrcoef(a[:, 1:].ravel(), a[:, :-1].ravel())[0, 1]  # neighbouring grains, one update
        assert abs(lag_step) < 4.0 / math.sqrt(n) and abs(lag_grain) < 4.0 / math.sqrt(n)
    assert abs(np.corrcoef(x[..., 0].ravel(), x[..., 1].ravel())[0, 1]) < 4.0 / math.sqrt(n)  # u' and w' draws
    assert stats.kstest(x.ravel(), "norm").pvalue > 1e-4
    # other seeds, other numbers
    assert np.corrcoef(x.ravel(), gaussian_table(3.0, 8.0, steps, grains).ravel())[0, 1] < 4.0 / math.sqrt(2 * n)
    assert not np.array_equal(x, gaussian_table(4.0, 7.0, steps, grains))


def test_a_grain_gets_its_numbers_whatever_its_place_in_the_array():
    steps = np.array([0, 10, 20], dtype=np.int64)
    ids = np.random.default_rng(5).permutation(300).astype(float)
    ordered = gaussian_table(1.0, 0.0, steps, np.arange(300.0))
    shuffled = gaussian_table(1.0, 0.0, steps, ids)
    np.testing.assert_array_equal(shuffled, ordered[:, ids.astype(int)])


# -- well mixed (Thomson 1987) -------------------------------------------------------------------

def well_mixed_run(u_star, law, height_plus, n, seed, duration):
    """Tracers uniform over [0, H] (H = height_plus viscous lengths), reflecting walls at 0 and H, in the model's
    particle-free steady wind over a wall at z = 0; their heights in viscous lengths after ``duration`` and
    after half of it (in units of the mixing time H / (kappa u_*))."""
    lv = NU / u_star
    H = height_plus * lv
    dz = 0.5 * lv
    nz = int(round(1.2 * H / dz))
    u, l = steady_profile(nz, dz, 0.0, u_star, NU, Duran2012MixingLength())
    rng = np.random.default_rng(seed)
    P = particles(rng.uniform(0.0, H, n), n)
    P[7] = rng.standard_normal(n)  # the Eulerian velocity distribution: Gaussian, the local variances
    P[8] = rng.standard_normal(n)
    t_min = 1.0 / (law.sigma_w**2 * law.schmidt) * NU / u_star**2  # T_L at the wall (Eq. T2: l/ul = 1/|du/dz|)
    h = 0.1 * t_min
    nupd = int(round(duration * H / (KAPPA * u_star) / h / 2))
    tp = law.kernel_parameters(seed)
    out = []
    for half in range(2):
        advance(P, tp, drag_parameters(), u, l, dz, nz, nz * dz, 0.0, law.ceiling * u_star, 0.0, H, h, 0.0, 0.0,
                TRACER_D, TRACER_M, True, half * nupd, nupd)
        out.append(P[0] / lv)
    return out


EDGES_PLUS = np.array([0.0, 2.0, 5.0, 10.0, 20.0, 40.0])  # then every 20 viscous lengths to H


def occupancy(z_plus, height_plus):
    edges = np.concatenate([EDGES_PLUS, np.arange(60.0, height_plus, 20.0), [height_plus]])
    counts = np.histogram(z_plus, edges)[0]
    return counts, np.diff(edges) / height_plus * z_plus.size


@pytest.mark.slow  # 10,000 tracers over a mixing time, three times (~55 s)
@settings(max_examples=3, deadline=None)
@given(u_star=st.floats(0.05, 0.5), sigma_w=st.floats(1.1, 1.4), ratio=st.floats(1.6, 2.2),
       schmidt=st.floats(0.7, 1.3), height_plus=st.integers(60, 120), seed=st.integers(0, 2**31))
def test_tracers_stay_well_mixed(u_star, sigma_w, ratio, schmidt, height_plus, seed):
    """Thomson's well-mixed criterion: tracers started uniform, with the Eulerian velocity distribution, stay
    uniform over one mixing time H/(kappa u_*) (hundreds of Lagrangian times at the wall, tens at the top), where
    sigma_w rises from 0 at the wall to sigma_w u_* in the log layer. Chi-square against uniform occupancy of
    bins from the viscous sublayer up (10,000 independent tracers, so the multinomial law holds)."""
    law = LangevinTurbulence(cutoff=0.0, sigma_w=sigma_w, sigma_u=ratio * sigma_w, schmidt=schmidt)
    for z_plus in well_mixed_run(u_star, law, height_plus, 10_000, seed, duration=1.0):
        counts, expected = occupancy(z_plus, height_plus)
        assert stats.chisquare(counts, expected).pvalue > 1e-6, (counts / expected).round(3)


def test_without_the_drift_correction_tracers_gather_near_the_wall():
    """The same tracers without Thomson's term gather where sigma_w is small (that model's stationary density is
    proportional to 1/sigma_w): within half a mixing time the sublayer and buffer bins hold far more than
    their share, by many standard errors of the multinomial count."""
    law = LangevinTurbulence(cutoff=0.0, drift_correction=False)
    z_plus = well_mixed_run(0.1, law, 100, 10_000, 1, duration=0.5)[1]
    counts, expected = occupancy(z_plus, 100)
    near = slice(0, 3)  # z+ < 10
    excess = counts[near].sum() - expected[near].sum()
    assert excess > 10.0 * math.sqrt(expected[near].sum()), (counts / expected).round(3)
    assert counts[1] > 1.5 * expected[1]


# -- Rouse profile ---------------------------------------------------------------------------------

@pytest.mark.parametrize("d", [10e-6, pytest.param(15e-6, marks=pytest.mark.slow)])
def test_settling_grains_reach_the_rouse_profile(d):
    """Grains of 10 and 15 um (quartz) settling in a log-law wind (u_* = 0.05 m/s) between reflecting walls at 1 and
    40 cm reach c(z) ~ z^-P in the log layer, P = w_s / (kappa beta u_*), with w_s the drag law's terminal velocity
    (DragLaw.terminal_velocity) and beta the model's ratio of the grains' eddy diffusivity to that of momentum,
    1 / (Sc sqrt(1 + (beta_c w_s / sigma_w)^2)) (crossing trajectories, Eq. T9). P is fitted to the time-averaged
    histogram over [3, 20] cm (clear of both walls by several Lagrangian lengths 0.33 z) in each of 8 independent
    groups, after a burn-in from a log-uniform start (neither size's profile); tolerance 4 standard errors of
    their mean. The grains' response time is below 1 % of the Lagrangian
    time there, so their inertia does not matter at this tolerance."""
    rho_p, g, u_star = 2650.0, 9.81, 0.05
    zlo, zhi = 0.01, 0.4
    law = LangevinTurbulence(cutoff=0.0)
    drag = Duran2012Drag()
    w_s = drag.terminal_velocity(d, rho_p, RHO_F, NU, g)
    predicted = w_s / (KAPPA * law.rouse_beta(w_s, u_star) * u_star)
    u, l, dz, nz = log_law(u_star, zhi)
    n = 6000
    rng = np.random.default_rng(11)
    P = particles(zlo * (zhi / zlo) ** rng.uniform(0.0, 1.0, n), n)  # log-uniform: neither size's profile
    P[2] = -w_s
    m = rho_p * math.pi / 6.0 * d**3
    h = 0.01  # T_L is 52 ms at the lower wall, 157 ms at the bottom of the fit
    burn, every, total = 25.0, 0.1, 55.0  # burn: 1.3 mixing times zhi / (kappa u_*), and the fall time zhi / w_s
    tp, dp = law.kernel_parameters(2), drag_parameters()
    g_eff = g * (1.0 - RHO_F / rho_p)
    step = int(round(burn / h))
    advance(P, tp, dp, u, l, dz, nz, zhi, 0.0, u_star, zlo, zhi, h, g_eff, 0.0, d, m, False, 0, step)
    edges = np.geomspace(3 * zlo, 0.5 * zhi, 9)
    hist = np.zeros((GROUPS, edges.size - 1))
    group = np.arange(n) % GROUPS
    per = int(round(every / h))
    while step * h < total:
        advance(P, tp, dp, u, l, dz, nz, zhi, 0.0, u_star, zlo, zhi, h, g_eff, 0.0, d, m, False, step, per)
        step += per
        for k in range(GROUPS):
            hist[k] += np.histogram(P[0, group == k], edges)[0]
    centres = np.sqrt(edges[1:] * edges[:-1])
    fits = np.array([-np.polyfit(np.log(centres), np.log(hk / np.diff(edges)), 1)[0] for hk in hist])
    se = fits.std(ddof=1) / math.sqrt(GROUPS)
    assert se < 0.05 * predicted  # the test can tell
    assert abs(fits.mean() - predicted) < 4.0 * se, (fits.mean(), se, predicted, w_s)


# -- eddy diffusivity ------------------------------------------------------------------------------

def test_the_spread_of_tracers_from_one_height_grows_as_diffusion_with_k_kappa_ustar_z():
    """Tracers released at z0 = 4 cm in a log-law wind (u_* = 0.2 m/s): the diffusion equation with
    K = kappa u_* z / Sc gives d<z>/dt = k and d var(z)/dt = 2 k <z> (k = kappa u_* / Sc) at every time. The model's
    diffusion limit K = sigma_w^2 T_L holds where its Lagrangian length sigma_w T_L = kappa z / (c_w Sc) is small
    against the height; with the surface-layer c_w = 1.25 it is a third of the height, so the test takes
    c_w = 5 (K unchanged, Lagrangian length 0.08 z; docs/physics.md says what the default gives). Slopes over
    10 to 40 Lagrangian times of the release height, 8 independent groups; tolerance 4 standard errors plus the
    O((sigma_w T_L / z)^2) = 0.7 % departure from the limit."""
    u_star, z0, n = 0.2, 0.04, 20_000
    law = LangevinTurbulence(cutoff=0.0, sigma_w=5.0, sigma_u=9.6)
    u, l, dz, nz = log_law(u_star, 1.0)
    k = KAPPA * u_star / law.schmidt
    t_l = law.lagrangian_time(z0, u_star)
    rng = np.random.default_rng(3)
    P = particles(np.full(n, z0), n)
    P[7] = rng.standard_normal(n)
    P[8] = rng.standard_normal(n)
    h = 0.05 * t_l
    records, per = 40, int(round(40 * t_l / h / 40))
    group = np.arange(n) % GROUPS
    times, means, variances = [], [], []
    for r in range(records):
        advance(P, law.kernel_parameters(4), drag_parameters(), u, l, dz, nz, nz * dz, 0.0, u_star, 1e-3, nz * dz, h,
                0.0, 0.0, TRACER_D, TRACER_M, True, r * per, per)
        times.append((r + 1) * per * h)
        means.append([P[0, group == g].mean() for g in range(GROUPS)])
        variances.append([P[0, group == g].var() for g in range(GROUPS)])
    times, means, variances = np.array(times), np.array(means), np.array(variances)
    sel = times >= 10 * t_l
    rise = np.array([np.polyfit(times[sel], means[sel, g], 1)[0] / k for g in range(GROUPS)])
    spread = np.array([np.polyfit(times[sel], variances[sel, g], 1)[0] / (2 * k * means[sel, g].mean())
                       for g in range(GROUPS)])
    for ratio in (rise, spread):
        se = ratio.std(ddof=1) / math.sqrt(GROUPS)
        assert se < 0.05
        assert abs(ratio.mean() - 1.0) < 4.0 * se + 0.007, (ratio.mean(), se)
    assert P[0].max() < 0.5  # the cloud stayed in the log layer, far from the top of the grid
