"""Eq. 12: the part of a sphere in each horizontal slab; Eq. 10-11 on the grid."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from saltation.kernels.slabs import deposit, slab_volume, slab_volumes

diam = st.floats(1e-5, 2e-3)
centre = st.floats(-5e-3, 5e-3)


@settings(max_examples=300, deadline=None)
@given(d=diam, zc=centre, cuts=st.lists(st.floats(-1e-2, 1e-2), min_size=1, max_size=30))
def test_slab_volumes_nonnegative_and_sum_to_sphere(d, zc, cuts):
    # any slicing: arbitrary sorted cut heights, closed by planes far below and above the sphere
    edges = np.sort(np.array([-1.0] + cuts + [1.0]))
    v = slab_volumes(zc, d, edges)
    assert np.all(v >= -1e-18 * d**3)
    assert math.isclose(v.sum(), math.pi * d**3 / 6, rel_tol=1e-12)


@settings(max_examples=200, deadline=None)
@given(d=diam, a=st.floats(-2e-3, 2e-3), b=st.floats(-2e-3, 2e-3))
def test_compiled_slab_volume_matches_python(d, a, b):
    """Both are a difference of two cumulative volumes of order the sphere volume V, so they agree to round-off
    of V (a thin cap at the edge of the sphere has a relative error of eps V / V_cap, not eps)."""
    lo, hi = min(a, b), max(a, b)
    expect = slab_volumes(0.0, d, [lo, hi])[0]
    V = math.pi * d**3 / 6
    assert math.isclose(slab_volume(0.5 * d, lo, hi), expect, rel_tol=1e-12, abs_tol=1e-13 * V)


def test_hemisphere_is_half():
    d = 2.5e-4
    assert math.isclose(slab_volume(d / 2, 0.0, 1.0), math.pi * d**3 / 12, rel_tol=1e-14)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(-3e-4, 0.21), st.floats(5e-5, 7e-4), st.floats(-5, 5)), min_size=1,
                max_size=20))
def test_deposit_conserves_volume_and_force(items):
    """Eq. 10-11: summed over slabs, each grain contributes its whole volume and its whole force."""
    z = np.array([t[0] for t in items])
    d = np.array([t[1] for t in items])
    f = np.array([t[2] for t in items]) * 1e-6
    vol = math.pi / 6 * d**3
    Lx, dz, nz = 0.025, 2e-4, 1000
    Fx = np.zeros(nz + 1)
    Phi = np.zeros(nz + 1)
    deposit(z, d, f, vol, len(z), Lx, dz, nz, Fx, Phi)
    # a grain of width d_i: Phi_j Lx d dz summed is V only for a single grain, so compare weighted sums
    inside = (z - d / 2 < (nz + 0.5) * dz) & (z + d / 2 > -0.5 * dz)
    assert math.isclose(Fx.sum() * dz * Lx, np.sum(f[inside] / d[inside]), rel_tol=1e-10, abs_tol=1e-18)
    assert math.isclose(Phi.sum() * dz * Lx, np.sum(vol[inside] / d[inside]), rel_tol=1e-10, abs_tol=1e-18)
    assert np.all(Phi >= 0)
