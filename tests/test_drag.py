"""Fluid force on a grain (Eq. 3-5) and the terminal fall velocity."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from saltation.kernels import loops
from saltation.laws.drag import Duran2012Drag

from conftest import grains, simulation

RHO_F, NU, RHO_P, G = 1.225, 1.4e-5, 2700.0, 9.81
LAW = Duran2012Drag()


def independent_terminal_velocity(d):
    """Root of m g (1 - rho_f/rho_p) = pi/8 rho_f d^2 Cd(Ru) v^2 with Cd written as in Eq. 5."""
    weight = (RHO_P - RHO_F) * math.pi / 6 * d**3 * G

    def balance(v):
        ru = v * d / NU
        cd = (math.sqrt(0.5) + math.sqrt(24.0 / ru)) ** 2
        return math.pi / 8 * RHO_F * d**2 * cd * v * v - weight

    return brentq(balance, 1e-6, 100.0, xtol=1e-14)


def test_terminal_velocity_quoted_in_docs_physics():
    assert LAW.terminal_velocity(250e-6, RHO_P, RHO_F, NU, G) == pytest.approx(1.67, abs=0.01)


@pytest.mark.parametrize("d", [250e-6, 88e-6, 600e-6])
def test_falling_grain_reaches_terminal_velocity(d):
    """One grain falling in still air (flow.model = none keeps the drag, u = 0) reaches Eq. 3-5's v_t within 1 %."""
    vt = independent_terminal_velocity(d)
    assert vt == pytest.approx(LAW.terminal_velocity(d, RHO_P, RHO_F, NU, G), rel=1e-10)
    g = grains([0.01], [100.0], [d])
    # the floor (z = 0) is 100 m below; the fall covers 12 v_t^2/g, under 30 m for every size here. With it the
    # composition is the one of other drag scenes of the suite (one compile for all of them)
    sim = simulation(g, base=["flow.model=none", "run.progress=false", "bed.cache=false"])
    tau = vt / G  # relaxation time scale of the fall
    sim.advance(int(12 * tau / sim.dt))
    v = -sim.G[loops.VZ, 0]
    assert v == pytest.approx(vt, rel=0.01)
    assert abs(sim.G[loops.VX, 0]) < 1e-12
    assert sim.G[loops.Z, 0] > 50.0  # still far above the floor: it never touched it


@settings(max_examples=200, deadline=None)
@given(wx=st.floats(-30, 30), wz=st.floats(-30, 30), d=st.floats(2e-5, 2e-3))
def test_drag_opposes_slip_and_matches_eq3(wx, wz, d):
    fx, fz = LAW.evaluate(RHO_F, NU, wx, wz, d)
    w = math.hypot(wx, wz)
    # the force is along the slip (u - v): it opposes the grain's motion relative to the air
    assert fx * wx >= 0 and fz * wz >= 0
    if w > 1e-9:
        cd = (math.sqrt(0.5) + math.sqrt(24.0 / (w * d / NU))) ** 2
        expect = math.pi / 8 * RHO_F * d * d * cd * w
        assert math.hypot(fx, fz) == pytest.approx(expect * w, rel=1e-9)


@settings(max_examples=200, deadline=None)
@given(wx=st.floats(-30, 30), wz=st.floats(-30, 30), d=st.floats(2e-5, 2e-3))
def test_compiled_drag_equals_plain_python(wx, wz, d):
    p = LAW.kernel_parameters(RHO_F, NU)
    a = Duran2012Drag.kernel(p, wx, wz, d)
    b = LAW.evaluate(RHO_F, NU, wx, wz, d)
    assert np.allclose(a, b, rtol=1e-13, atol=0)


def test_generic_terminal_velocity_equals_closed_form():
    """The base-class root finder (any drag law) agrees with Duran2012Drag's closed form."""
    from saltation.laws.drag import DragLaw

    for d in (80e-6, 250e-6, 700e-6):
        generic = DragLaw.terminal_velocity(LAW, d, RHO_P, RHO_F, NU, G)
        assert generic == pytest.approx(LAW.terminal_velocity(d, RHO_P, RHO_F, NU, G), rel=1e-10)
