"""Contact law (Sec. 2.2): closed forms, Newton's third law, no energy gain, the angular momentum budget
with each grain's lever arm, rolling sign."""

import math

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st

from saltation.kernels import loops
from saltation.kernels.state import in_user_order
from saltation.laws.contact import LinearSpringDashpot

from conftest import grains, simulation

RHO = 2700.0
LAW = LinearSpringDashpot()


def mass(d):
    return RHO * math.pi / 6 * d**3


def momentum(sim):
    G = sim.G
    nm = sim.nm
    return np.array([np.sum(G[loops.M, :nm] * G[loops.VX, :nm]), np.sum(G[loops.M, :nm] * G[loops.VZ, :nm])])


def energy(sim):
    return sim.kinetic_energy()


LX = 0.025  # the domain length of the default scene: positions are periodic in it
EPS = np.finfo(float).eps


def _image(dx):
    """The periodic x separation brought into [-LX/2, LX/2] without rounding it (exact for |dx| < 1.5 LX)."""
    return np.where(dx > 0.5 * LX, dx - LX, np.where(dx < -0.5 * LX, dx + LX, dx))


class AngularBudget:
    """The angular momentum about y of two grains in vacuum, and what the contact law says it must gain.

    ``L = sum m (z v_x - x v_z) + I w`` about a fixed point (the first grain's start), ``I = m d^2/10``
    (docs/physics.md, Sec. 2), with x unwrapped across the periodic boundary. The sign is that of the spin:
    a positive w turns +z towards +x, as ``z p_x - x p_z`` does.

    Between two grains (i, j) the force on i is ``fn n + ft t`` and both get the torque ``(d/2) ft``, each with
    its own diameter. The orbital torque of the pair is ``(r_i - r_j) x F_i = -r ft`` (r the distance of the
    centres), the spin torques add up to ``(d_i + d_j)/2 ft``, so ``dL/dt = delta ft``: a lever arm of d/2 is
    not the distance to the contact point while the grains overlap, and L drifts by the integral of
    ``delta ft``. A drift (``x += h v``) leaves each ``r x p`` unchanged, a kick changes L by ``dt`` times the
    torque at the positions where the force was evaluated, so in the discrete scheme the drift is exactly
    ``sum over steps of dt delta ft`` with delta and ft at those positions. Position Verlet (the scene
    default, named in each test) evaluates the force at ``x_mid = x_end - (dt/2) v_end``; ``ft`` is read
    back from the force on grain 0 as ``F_0 . t`` with ``t`` from ``n = (r_0 - r_1)/r``, the same value for
    either order of the pair in the list.

    Each grain's spin gains ``(d_k/2) sum dt ft`` and its torque row holds ``(d_k/2) ft``: a lever arm taken
    from the other grain breaks both, and shifts the drift of L by ``(d_i - d_j)/2 sum dt ft``.
    """

    def __init__(self, sim):
        # the reconstruction of x_mid below is position Verlet's
        assert tuple(sim.coupler.integrator.stages) == (("drift", 0.5), ("force",), ("kick", 1.0), ("drift", 0.5))
        self.sim = sim
        G = in_user_order(sim.G)
        self.d = G[loops.D, :2].copy()
        self.m = RHO * math.pi / 6 * self.d**3
        self.inertia = self.m * self.d**2 / 10
        self.origin = (G[loops.X, 0], G[loops.Z, 0])
        self.x = G[loops.X, :2].copy()  # unwrapped
        self.xprev = self.x.copy()
        self.w0 = G[loops.OM, :2].copy()
        self.L0 = self.angular_momentum(G)
        self.drift = 0.0  # sum dt delta ft
        self.bound = 0.0  # sum dt delta |ft|
        self.impulse = 0.0  # sum dt ft
        self.force = 0.0  # sum dt |F_0|
        self.wmax = np.abs(self.w0)
        self.steps = 0
        self.lever_error = 0.0  # largest |TQ_k - (d_k/2) ft| over d_k |F_0|
        self.scale = self._scale(G)

    def _scale(self, G):
        """The size of what round-off touches in one step: the momenta times the positions they multiply
        (positions near LX are rounded to eps LX, hence LX + |r|), and the spins."""
        r = np.hypot(self.x - self.origin[0], G[loops.Z, :2] - self.origin[1])
        v = np.hypot(G[loops.VX, :2], G[loops.VZ, :2])
        return float(np.sum(self.m * (LX + r) * v) + np.sum(np.abs(self.inertia * G[loops.OM, :2])))

    def angular_momentum(self, G):
        x0, z0 = self.origin
        return float(np.sum(self.m * ((G[loops.Z, :2] - z0) * G[loops.VX, :2] - (self.x - x0) * G[loops.VZ, :2])
                            + self.inertia * G[loops.OM, :2]))

    def step(self):
        """Advance one step; returns the grains in the user's order."""
        sim = self.sim
        sim.advance(1)
        G = in_user_order(sim.G)
        x = G[loops.X, :2]
        self.x = self.x + _image(x - self.xprev)
        self.xprev = x.copy()
        h = 0.5 * sim.dt
        xm = self.x - h * G[loops.VX, :2]
        zm = G[loops.Z, :2] - h * G[loops.VZ, :2]
        r = math.hypot(xm[0] - xm[1], zm[0] - zm[1])
        tx, tz = -(zm[0] - zm[1]) / r, (xm[0] - xm[1]) / r
        delta = 0.5 * (self.d[0] + self.d[1]) - r
        ft = G[loops.FX, 0] * tx + G[loops.FZ, 0] * tz
        if delta > 0.0:
            self.drift += sim.dt * delta * ft
            self.bound += sim.dt * delta * abs(ft)
            self.impulse += sim.dt * ft
            self.force += sim.dt * math.hypot(G[loops.FX, 0], G[loops.FZ, 0])
            # relative to |F_0|: t is rebuilt from positions rounded to eps LX, an angle error of about
            # eps LX / r, so ft is known to that times |F_0| (the normal force is most of it)
            err = np.abs(G[loops.TQ, :2] - 0.5 * self.d * ft) / (np.hypot(G[loops.FX, 0], G[loops.FZ, 0]) * self.d)
            self.lever_error = max(self.lever_error, float(err.max()))
        self.steps += 1
        self.scale = max(self.scale, self._scale(G))
        self.wmax = np.maximum(self.wmax, np.abs(G[loops.OM, :2]))
        return G

    def change(self, G):
        return self.angular_momentum(G) - self.L0

    def roundoff(self):
        """What round-off can do to L over the run: each step rounds the positions twice (two drifts) and the
        velocities and spins once (the kick), each by at most eps of ``scale``; 8 eps scale per step covers
        those roundings twice over, added up as if they never cancelled."""
        return 8 * EPS * self.scale * (self.steps + 1)


def test_closed_forms_of_docs_physics():
    """The figures docs/physics.md quotes for 250 um and 88 um pairs.

    docs/physics.md gives two significant figures; with Table 1's rounded k and nu_n the
    88 um restitution is 0.475 (0.48 with the unrounded Duran et al. formulas), so the
    tolerance is one unit in the last quoted figure.
    """
    m250 = mass(250e-6)
    assert LAW.collision_time(m250 / 2) == pytest.approx(1.59e-4, rel=5e-3)
    assert LAW.restitution(m250 / 2) == pytest.approx(0.86, abs=5e-3)
    m88 = mass(88e-6)
    assert LAW.collision_time(m88 / 2) == pytest.approx(3.4e-5, rel=1e-2)
    assert LAW.restitution(m88 / 2) == pytest.approx(0.48, abs=1e-2)


def _head_on(d=250e-6, v=1.0, fraction=0.005):
    g = grains([0.010, 0.010 + d + 2e-6], [0.05, 0.05], [d, d], vx=[v / 2, -v / 2])
    sim = simulation(g, f"run.time_step={fraction}", "run.skin=50 um")
    t, delta, vrel = [], [], []
    for _ in range(int(3 / fraction)):
        sim.advance(1)
        G = sim.G
        t.append(sim.time)
        delta.append(0.5 * (G[loops.D, 0] + G[loops.D, 1]) - abs(G[loops.X, 1] - G[loops.X, 0]))
        vrel.append(G[loops.VX, 1] - G[loops.VX, 0])
    return sim, np.array(t), np.array(delta), np.array(vrel)


def test_binary_head_on_collision_matches_closed_forms():
    """Two 250 um grains: duration and restitution within 1 % of t_c and e_n (docs/physics.md)."""
    d = 250e-6
    v = 1.0
    sim, t, delta, vrel = _head_on(d, v)
    inside = np.flatnonzero(delta > 0)
    assert inside.size > 10
    a, b = inside[0], inside[-1]
    # linear interpolation of the zero crossings of the overlap
    t_in = t[a - 1] + (t[a] - t[a - 1]) * (-delta[a - 1]) / (delta[a] - delta[a - 1])
    t_out = t[b] + (t[b + 1] - t[b]) * delta[b] / (delta[b] - delta[b + 1])
    m_eff = mass(d) / 2
    assert (t_out - t_in) == pytest.approx(LAW.collision_time(m_eff), rel=0.01)
    e = vrel[-1] / v  # the relative velocity was -v before the impact
    assert e == pytest.approx(LAW.restitution(m_eff), rel=0.01)
    # no rotation from a head-on impact
    assert np.all(np.abs(sim.G[loops.OM, :2]) < 1e-9)


@st.composite
def collision(draw):
    """(d1, d2, angle, speed, w1, w2, tang) of a pair that touches or misses for sure, never a grazing one.

    With the relative position r = gap n and velocity w = -speed n - 2 tang t, the closest approach is
    b = gap 2|tang| / sqrt(speed^2 + 4 tang^2). A touch takes b = beta gap with beta <= 0.88 (below
    0.9 R, since 0.9 R/gap > 0.882 for these sizes: R/gap > 0.9804 at d1 = d2 = 50 um); a miss takes
    speed <= 0.1 m/s and |tang| >= 1 m/s, so
    that beta >= 0.99875 > R/gap (at most 0.99857): the centres never come closer than R."""
    d1, d2 = draw(st.floats(50e-6, 700e-6)), draw(st.floats(50e-6, 700e-6))
    angle = draw(st.floats(-math.pi, math.pi))
    w1, w2 = draw(st.floats(-2000.0, 2000.0)), draw(st.floats(-2000.0, 2000.0))
    sign = draw(st.sampled_from([-1.0, 1.0]))
    if draw(st.booleans()):  # touch
        speed = draw(st.floats(0.05, 5.0))
        beta = draw(st.floats(0.0, 0.88))
        tang = sign * speed * beta / (2.0 * math.sqrt(1.0 - beta * beta))
    else:  # miss
        speed = draw(st.floats(0.05, 0.1))
        tang = sign * draw(st.floats(1.0, 5.0))
    return d1, d2, angle, speed, w1, w2, tang


@settings(max_examples=100, deadline=None)
@given(collision())
def test_isolated_collision_conserves_momentum_and_never_gains_energy_and_keeps_the_angular_budget(p):
    """For any collision the soft spring can represent (peak overlap below a quarter of the smaller
    diameter; with Table 1's k a 5 m/s head-on impact of two 0.5 mm grains would overlap by more than
    their radii, and such tunnelling is a hard case of its own).

    In vacuum the centres move on straight lines until they touch, so whether they touch is known
    beforehand: they do when the closest approach of the relative trajectory, b = |r x w| / |w|
    (r, w: relative position and velocity), is below the contact distance R = (d1 + d2)/2. A pair
    that touches must have reversed its normal relative velocity (approaching when the overlap
    appears, separating after it) and exchanged a repulsive normal impulse; a pair that misses
    must feel no force at all. Grazing cases, 0.9 R <= b <= R, where the touch may last only a
    step or two, are left out.

    Angular momentum (AngularBudget): with lever arms d/2 it is not conserved while the grains overlap; it
    changes by exactly sum dt delta ft (to round-off), so by at most sum dt delta |ft|, and each spin by
    (d_k/2) sum dt ft. 100 examples: about a quarter of a second each."""
    d1, d2, angle, speed, w1, w2, tang = p
    m_eff = mass(d1) * mass(d2) / (mass(d1) + mass(d2))
    assume(speed * math.sqrt(m_eff / LAW.stiffness) < 0.25 * min(d1, d2))
    c, s = math.cos(angle), math.sin(angle)
    gap = 0.5 * (d1 + d2) + 1e-6
    x1, z1 = 0.0125, 0.05
    x2, z2 = x1 + gap * c, z1 + gap * s
    # approach along the line of centres, plus a tangential part and spins
    vn = speed
    vx = [0.5 * vn * c - tang * s, -0.5 * vn * c + tang * s]
    vz = [0.5 * vn * s + tang * c, -0.5 * vn * s - tang * c]
    R = 0.5 * (d1 + d2)
    wx, wz = vx[1] - vx[0], vz[1] - vz[0]
    b = abs(gap * c * wz - gap * s * wx) / math.hypot(wx, wz)
    assert not 0.9 * R <= b <= R  # the strategy draws no grazing pair
    touches = b < R
    event("touch" if touches else "miss")
    g = grains([x1, x2 % 0.025], [z1, z2], [d1, d2], vx=vx, vz=vz, omega=[w1, w2])
    sim = simulation(g, "run.time_step=0.05", "run.integrator=position-verlet")
    budget = AngularBudget(sim)
    p0 = momentum(sim)
    e0 = energy(sim)
    v2_0 = np.array([vx[1], vz[1]])
    m1, m2 = mass(d1), mass(d2)
    tc = LAW.collision_time(m1 * m2 / (m1 + m2))
    steps = int(4 * (tc + 2e-6 / max(speed, 1e-3)) / sim.dt) + 10
    overlap, v_normal, normal = [], [], []
    for _ in range(steps):
        G = budget.step()  # in the user's order (the engine keeps the grains in cell order)
        rx = (G[loops.X, 1] - G[loops.X, 0] + 0.0125) % 0.025 - 0.0125  # minimum image, periodic x
        rz = G[loops.Z, 1] - G[loops.Z, 0]
        dist = math.hypot(rx, rz)
        n = np.array([rx, rz]) / dist  # from grain 0 to grain 1
        overlap.append(R - dist)
        v_normal.append((G[loops.VX, 1] - G[loops.VX, 0]) * n[0] + (G[loops.VZ, 1] - G[loops.VZ, 0]) * n[1])
        normal.append(n)
    overlap = np.array(overlap)
    p1 = momentum(sim)
    scale = np.abs(m1 * np.array(vx[0:1] + vz[0:1])).max() + 1e-30
    assert np.all(np.abs(p1 - p0) <= 1e-12 * (scale + np.abs(p0).max()))
    assert energy(sim) <= e0 * (1 + 1e-12)
    impulse = m2 * (in_user_order(sim.G)[[loops.VX, loops.VZ], 1] - v2_0)  # on grain 1, from grain 0
    change = budget.change(G)
    assert abs(change - budget.drift) <= budget.roundoff()
    assert abs(change) <= budget.bound + budget.roundoff()
    spin = budget.inertia * (G[loops.OM, :2] - budget.w0)
    # tolerances of test_oblique_collision_of_unequal_spinning_grains_keeps_the_angular_momentum_budget
    assert budget.lever_error < 1e-11
    allowed = 0.5 * budget.d * 1e-11 * budget.force + 2 * EPS * budget.steps * budget.inertia * budget.wmax
    assert np.all(np.abs(spin - 0.5 * budget.d * budget.impulse) <= allowed)
    if touches:
        inside = np.flatnonzero(overlap > 0)
        assert inside.size > 0, "the grains should have touched"
        first, last = inside[0], inside[-1]
        assert last + 1 < steps, "the collision should be over"
        assert v_normal[first] < 0 < v_normal[last + 1]  # approaching on contact, separating after it
        deepest = first + int(np.argmax(overlap[inside]))
        assert impulse @ normal[deepest] > 0  # pushed apart along the line of centres
    else:
        assert np.all(overlap <= 0)
        assert np.all(impulse == 0)  # no contact, no force: the velocities are untouched to the bit


def test_oblique_collision_of_unequal_spinning_grains_keeps_the_angular_momentum_budget():
    """Two mobile grains, 400 um and 150 um, spinning, meet obliquely in vacuum (Eq. 2 with lever arms d/2).

    What the contact law says (AngularBudget): L changes by exactly ``sum dt delta ft``, at most
    ``sum dt delta |ft|``; each spin by ``(d_k/2) sum dt ft``; each torque row holds ``(d_k/2) ft``.
    Tolerances: the identities hold to round-off. For L, AngularBudget.roundoff. For the lever arms, 1e-11 of
    |F| d: ft is rebuilt from positions known to eps LX, an angle of eps LX / r = 2e-14 at r = 275 um, times
    ten, while a wrong lever arm is off by (d0 - d1)/2 / d_k >= 0.3 of ft, itself a few per cent of |F| here.
    For the spins, that 1e-11 of (d_k/2) sum dt |F| plus the rounding of I w, 2 eps I |w| per step.

    The mutant that gives grain j the lever arm of grain i (``tq[j] += 0.5 * d[i] * ft`` in
    ``kernels/loops.py: _contact_range``) adds ``(d_i - d_j)/2 sum dt ft`` to the drift of L; the last
    assertion shows that this is more than ten times the whole allowed drift, so the mutant fails the
    bound on |dL| as well as the exact identities (it was run: docs/testing.md)."""
    d0, d1 = 400e-6, 150e-6
    R = 0.5 * (d0 + d1)
    gap = R + 2e-6
    angle = 0.6  # the line of centres, from grain 0 to grain 1, 34 degrees above +x
    c, s = math.cos(angle), math.sin(angle)
    x0, z0 = 0.0125, 0.05
    # approach at 0.3 + 0.3 m/s along the line of centres; grain 0 also slides across it at 0.4 m/s
    g = grains([x0, x0 + gap * c], [z0, z0 + gap * s], [d0, d1], vx=[0.3 * c - 0.4 * s, -0.3 * c],
               vz=[0.3 * s + 0.4 * c, -0.3 * s], omega=[3000.0, -1000.0])
    sim = simulation(g, "run.time_step=0.01", "run.integrator=position-verlet")
    budget = AngularBudget(sim)
    m0, m1 = mass(d0), mass(d1)
    tc = LAW.collision_time(m0 * m1 / (m0 + m1))
    steps = int((3 * tc + 2e-6 / 0.6) / sim.dt)  # closing the 2 um gap at 0.6 m/s, then the contact, thrice
    for _ in range(steps):
        G = budget.step()
    r = math.hypot(budget.x[1] - budget.x[0], G[loops.Z, 1] - G[loops.Z, 0])
    assert r > R, "the grains should have separated"
    assert budget.bound > 0 and abs(budget.impulse) > 0, "the grains should have touched, with friction"
    change = budget.change(G)
    # the exact budget of the scheme, and the bound the brief states
    assert abs(change - budget.drift) <= budget.roundoff()
    assert abs(change) <= budget.bound + budget.roundoff()
    assert budget.roundoff() < 1e-3 * budget.bound  # the round-off allowance is not what lets it pass
    # each grain's own lever arm: in its torque and in its spin
    assert budget.lever_error < 1e-11
    spin = budget.inertia * (G[loops.OM, :2] - budget.w0)
    allowed = 0.5 * budget.d * 1e-11 * budget.force + 2 * EPS * budget.steps * budget.inertia * budget.wmax
    assert np.all(np.abs(spin - 0.5 * budget.d * budget.impulse) <= allowed)
    assert np.all(allowed < 1e-6 * np.abs(spin))  # and that allowance is no licence
    # the mutant's extra drift, (d0 - d1)/2 |sum dt ft|, is far outside what is allowed
    assert 0.5 * (d0 - d1) * abs(budget.impulse) > 10 * budget.bound


def test_contact_forces_are_equal_and_opposite(rng):
    """A dense random cluster: the contact forces sum to zero to round-off."""
    n = 60
    d = rng.uniform(80e-6, 400e-6, n)
    x = 0.005 + rng.uniform(0, 2e-3, n)
    z = 0.05 + rng.uniform(0, 2e-3, n)
    g = grains(x, z, d, vx=rng.normal(0, 1, n), vz=rng.normal(0, 1, n), omega=rng.normal(0, 1e3, n))
    sim = simulation(g, "grains.overlap_limit=10", "run.max_overlap=10")  # crushed together
    G = sim.G
    fx, fz = G[loops.FX, :n], G[loops.FZ, :n]
    assert np.count_nonzero(fx) > n // 2  # the cluster really is in contact
    scale = np.abs(fx).max()
    assert abs(fx.sum()) < 1e-12 * scale * n
    assert abs(fz.sum()) < 1e-12 * scale * n
    p0 = momentum(sim)
    sim.advance(500)
    assert np.allclose(momentum(sim), p0, rtol=0, atol=1e-13 * np.abs(p0).max() + 1e-22)


def test_sliding_grain_is_spun_up_towards_rolling():
    """Sign convention of Eq. 2: a grain sliding in +x over a fixed grain gains positive w (rolling),
    and by exactly the angular impulse of the friction force that slows it.

    The torque (d/2) ft and the linear impulse of the tangential force come from the same ft, so
    with no other force along x, I dw = -(d/2) m dv_x with I = m d^2/10. Set-up that leaves only the
    tangential force: vacuum (no gravity, no drag); a normal spring 1e-12 of Table 1's and no normal
    damping, so the normal force (<= k delta0 ~ 4e-21 N, against ft = nu_t v ~ 9e-9 N) is nothing; no
    Coulomb cap (friction = inf, the paper's pure viscous law), which that tiny normal force would
    otherwise set to zero. The grain then grazes the fixed one on a straight line at height
    d - delta0, from dx = -c to +c (c = sqrt(2 d delta0)); the contact normal tilts by theta = dx/d,
    so the x-part of the tangential impulse is ft cos(theta): averaged over the uniform sweep in dx,
    I dw = -(d/2) m dv_x (1 + <theta^2>/2) = -(d/2) m dv_x (1 + delta0/(3 d)), here 1.3e-6. What is
    left: (delta0/d)^2 ~ 2e-11, the steps cut by the edges of the contact, (dt/T)(delta0/d) ~ 6e-10
    (T = 2c/v = 7000 steps), and the slip's own change, 3.5 |dv_x|/v ~ 5e-5, in the weights of
    theta^2, ~ 1e-10: 1e-8 covers them ten times and is a hundred times below the tilt term."""
    d = 250e-6
    v = 0.2
    delta0 = 1e-9
    c = math.sqrt(d**2 - (d - delta0) ** 2)
    g = grains([0.0100 - 2 * c, 0.0100], [d - delta0, 0.0], [d, d], vx=[v, 0.0], fixed=[False, True])
    sim = simulation(g, "contact.stiffness=4.3e-12 kg/s^2", "contact.normal_damping=0 kg/s", "contact.friction=inf",
                     "run.time_step=1e-9 s")
    slip0 = v - 0.5 * d * 0.0
    sim.advance(int(round(4 * c / v / sim.dt)))  # from dx = -2c to +2c: the whole contact
    G = sim.G
    assert G[loops.X, 0] - 0.0100 > 1.5 * c  # past the contact
    w = G[loops.OM, 0]
    vx = G[loops.VX, 0]
    assert w > 0
    assert abs(vx - 0.5 * d * w) < slip0
    m = mass(d)
    inertia = m * d**2 / 10
    angular = inertia * w  # omega was 0
    linear = -(d / 2) * m * (vx - v) * (1 + delta0 / (3 * d))
    assert angular == pytest.approx(linear, rel=1e-8, abs=0)  # abs=0: pytest.approx would otherwise accept 1e-12 N m s


def test_coulomb_cap_limits_tangential_force():
    law = LinearSpringDashpot(tangential_damping=1.0, friction=0.3)
    fn, ft = law.evaluate(1e-7, 0.0, 2.0, 1e-8, 1e-4)
    assert fn == pytest.approx(4.3e-7)
    assert ft == pytest.approx(-0.3 * fn)
    law = LinearSpringDashpot(clamp_attractive=True)
    fn, _ = law.evaluate(1e-9, -10.0, 0.0, 1e-8, 1e-4)
    assert fn == 0.0


@pytest.mark.parametrize("integrator", ["velocity-verlet",
                                        # each other integrator compiles a step of its own (~30 s): -m slow
                                        pytest.param("position-verlet", marks=pytest.mark.slow),
                                        pytest.param("symplectic-euler", marks=pytest.mark.slow)])
def test_every_integrator_reproduces_the_binary_collision(integrator):
    """Each registered integrator converges to the closed-form restitution (within 1 % at dt = t_c/200)."""
    d, v = 250e-6, 1.0
    g = grains([0.010, 0.010 + d + 2e-6], [0.05, 0.05], [d, d], vx=[v / 2, -v / 2])
    # the floor, 5 cm below the pair, never touches it; with it the composition is the one test_fused_step's
    # DEM scenes and the bed settling compile (one compile for all of them)
    sim = simulation(g, "run.time_step=0.005", f"run.integrator={integrator}", "contact.floor=true")
    sim.advance(int(3 / 0.005))
    e = (sim.G[loops.VX, 1] - sim.G[loops.VX, 0]) / v
    assert e == pytest.approx(LAW.restitution(mass(d) / 2), rel=0.01)


@pytest.mark.slow  # a new integrator is a step of its own to compile (~30 s)
def test_a_new_integrator_is_a_subclass():
    from saltation.kernels.integrators import INTEGRATORS, Integrator

    class LeapfrogForceFirst(Integrator):
        name = "test-kick-drift"
        stages = (("force",), ("kick", 1.0), ("drift", 1.0))

    assert INTEGRATORS["test-kick-drift"] is LeapfrogForceFirst
    d, v = 250e-6, 1.0
    g = grains([0.010, 0.010 + d + 2e-6], [0.05, 0.05], [d, d], vx=[v / 2, -v / 2])
    sim = simulation(g, "run.time_step=0.005", "run.integrator=test-kick-drift", "contact.floor=true")
    sim.advance(600)
    assert (sim.G[loops.VX, 1] - sim.G[loops.VX, 0]) / v == pytest.approx(LAW.restitution(mass(d) / 2), rel=0.01)


def test_infinite_friction_is_the_papers_pure_viscous_law():
    law = LinearSpringDashpot(friction=float("inf"))
    for fn_args in [(1e-7, 0.0), (1e-9, -10.0)]:  # pressed together, and in the attractive damping tail
        fn, ft = law.evaluate(*fn_args, 3.0, 1e-8, 1e-4)
        assert ft == pytest.approx(-4.4e-8 * 3.0)


def _spectral_radius(dt, k, c, m, scheme):
    """The largest |eigenvalue| of one step of ``scheme`` on ``m x'' = -k x - c v``, state (x, v, F): velocity
    Verlet evaluates the force with the half-step velocity, position Verlet with the start-of-step one
    (kernels/integrators.py)."""
    step = np.zeros((3, 3))
    for col in range(3):
        x, v, F = np.eye(3)[col]
        if scheme == "velocity-verlet":
            v += 0.5 * dt * F / m
            x += dt * v
            F = -k * x - c * v
            v += 0.5 * dt * F / m
        else:
            x += 0.5 * dt * v
            F = -k * x - c * v
            v += dt * F / m
            x += 0.5 * dt * v
        step[:, col] = x, v, F
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def _largest_stable_step(k, c, m, scheme, guess):
    lo, hi = 0.0, 10.0 * guess
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _spectral_radius(mid, k, c, m, scheme) <= 1.0 + 1e-12 else (lo, mid)
    return lo


@pytest.mark.parametrize("scheme", ["velocity-verlet", "position-verlet"])
@pytest.mark.parametrize("d", [250e-6, 50e-6])
def test_stability_limit_is_the_largest_stable_step_of_the_verlet_schemes(scheme, d):
    """``stability_limit`` (which bounds run.time_step) is where the scheme's step on the damped oscillator
    of a contact stops being stable, found here from the eigenvalues of one step. The normal spring and
    damping (Table 1) set it; with a tangential damping large enough, the slip sets it instead: under
    ``ft = -nu_t vt`` alone the slip of two equal grains relaxes as a mass ``m_t`` with ``1/m_t = 1/m_i +
    1/m_j + d_i^2/(4 I_i) + d_j^2/(4 I_j) = 3.5 / m_eff`` (I = m d^2/10, Eq. 2), an oscillator without spring.
    Tolerance 1e-9: the bisection ends at 1e-30 of the step, the eigenvalues are computed to ~1e-13."""
    m_eff = mass(d) / 2
    law = LinearSpringDashpot()
    normal = _largest_stable_step(4.3, 2.1e-5, m_eff, scheme, law.collision_time(m_eff))
    assert law.stability_limit(m_eff) == pytest.approx(normal, rel=1e-9)
    assert LinearSpringDashpot(tangential_damping=0.0).stability_limit(m_eff) == pytest.approx(normal, rel=1e-9)
    sticky = LinearSpringDashpot(tangential_damping=1e-3)  # the slip relaxes faster than the spring rings
    m_t = 1.0 / (2 / mass(d) + 2 * d**2 / (4 * mass(d) * d**2 / 10))
    slip = _largest_stable_step(0.0, 1e-3, m_t, scheme, m_t / 1e-3)
    assert slip < normal
    assert sticky.stability_limit(m_eff) == pytest.approx(slip, rel=1e-9)


def test_collision_time_is_infinite_only_for_a_contact_that_does_not_ring():
    """``t_c = pi / sqrt(k/m_eff - (nu_n/(2 m_eff))^2)`` while the contact oscillates; critically damped
    (zeta = 1) or overdamped it never rebounds: infinite. A 10 kg body on Table 1's spring rings slowly,
    k/m_eff = 0.43 s^-2 (below 1: the test that only the sign decides)."""
    k = 4.3
    for m_eff in (10.0, mass(250e-6)):
        w2 = k / m_eff - (2.1e-5 / (2 * m_eff)) ** 2
        assert LAW.collision_time(m_eff) == pytest.approx(math.pi / math.sqrt(w2), rel=1e-12)
    m_eff = mass(50e-6)
    critical = 2 * math.sqrt(k * m_eff)  # zeta = 1
    assert LinearSpringDashpot(normal_damping=critical).collision_time(m_eff) == math.inf
    assert LinearSpringDashpot(normal_damping=2 * critical).collision_time(m_eff) == math.inf
    assert math.isfinite(LinearSpringDashpot(normal_damping=0.999 * critical).collision_time(m_eff))


def test_no_tangential_force_while_the_normal_force_pulls_under_a_finite_friction():
    """With the cap |ft| <= mu max(fn, 0) (contact.friction finite), a contact whose damping makes the normal
    force attractive (separating fast, fn < 0) transmits no tangential force at all, however large the slip;
    with friction = inf (the paper's law) the viscous ft stays."""
    for mu in (0.5, 3.0):
        law = LinearSpringDashpot(friction=mu)
        fn, ft = law.evaluate(1e-9, -10.0, 5.0, 1e-8, 1e-4)
        assert fn < 0 and ft == 0.0
        fn, ft = LinearSpringDashpot.kernel(law.parameters(), 1e-9, -10.0, -5.0, 1e-8, 1e-4)
        assert fn < 0 and ft == 0.0
    fn, ft = LinearSpringDashpot(friction=math.inf).evaluate(1e-9, -10.0, 5.0, 1e-8, 1e-4)
    assert fn < 0 and ft == pytest.approx(-4.4e-8 * 5.0)
