"""psi6 of a 2D packing (observe/packing.py) against lattices whose answer is known and a brute-force count."""

import numpy as np
import pytest

from saltation.observe.packing import bed_order, psi6


def _triangular(nx, nz, a):
    i, j = np.meshgrid(np.arange(nx), np.arange(nz))
    return ((i + 0.5 * (j % 2)) * a).ravel(), (j * a * np.sqrt(3) / 2).ravel()


def test_a_triangular_lattice_is_perfectly_ordered_and_a_square_one_not_at_all():
    a = 250e-6
    x, z = _triangular(20, 10, a)
    r = bed_order(x, z, np.full(x.size, a), length=20 * a)
    assert r["psi6_local"] == pytest.approx(1.0, abs=1e-12) and r["psi6_global"] == pytest.approx(1.0, abs=1e-12)
    p, n = psi6(x, z, np.full(x.size, a), 20 * a)
    assert set(n[(z > 0) & (z < z.max())]) == {6}  # interior grains: six neighbours; the x wrap closes every row
    # a square lattice: four bonds at 90 degrees, exp(6 i theta) = 1, -1, 1, -1
    i, j = np.meshgrid(np.arange(20), np.arange(10))
    r = bed_order((i * a).ravel(), (j * a).ravel(), np.full(200, a), length=20 * a)
    # the top and bottom rows (40 of 200 grains) have 3 bonds, left, right and one vertical: |1 + 1 - 1| / 3
    assert r["psi6_local"] == pytest.approx(40 / 200 / 3, abs=1e-12)
    interior = psi6((i * a).ravel(), (j * a).ravel(), np.full(200, a), 20 * a)[0][((j > 0) & (j < 9)).ravel()]
    assert np.max(np.abs(interior)) == pytest.approx(0.0, abs=1e-12)


def test_psi6_does_not_depend_on_where_the_periodic_seam_is_and_rotates_as_exp_6_i_alpha():
    a = 250e-6
    x, z = _triangular(20, 10, a)
    rng = np.random.default_rng(3)
    x = x + rng.normal(0, 0.03 * a, x.size)
    z = z + rng.normal(0, 0.03 * a, x.size)
    d = np.full(x.size, a)
    p0, _ = psi6(x, z, d, 20 * a)
    p1, _ = psi6(np.mod(x + 7.3 * a, 20 * a), z, d, 20 * a)
    assert np.allclose(p0, p1, atol=1e-12)
    # rotation of an open patch (no periodic neighbour within reach: a long domain)
    alpha = 0.37
    c, s = np.cos(alpha), np.sin(alpha)
    q0, _ = psi6(x, z, d, 1.0)
    q1, _ = psi6(c * x - s * z + 0.1, s * x + c * z, d, 1.0)
    ok = np.isfinite(q0.real)
    assert np.allclose(q1[ok], q0[ok] * np.exp(6j * alpha), atol=1e-12)


def test_psi6_of_a_random_polydisperse_packing_is_the_brute_force_sum():
    rng = np.random.default_rng(11)
    n, length = 300, 5e-3
    d = 250e-6 * 2.0 ** rng.normal(0, 0.5, n)
    x = rng.uniform(0, length, n)
    z = rng.uniform(0, 4e-3, n)
    p, count = psi6(x, z, d, length)
    for j in range(n):
        bonds = []
        for k in range(n):
            if k == j:
                continue
            dx = x[k] - x[j]
            dx -= length * round(dx / length)
            dz = z[k] - z[j]
            if np.hypot(dx, dz) < 0.5 * (d[j] + d[k]) * 1.1:
                bonds.append(np.exp(6j * np.arctan2(dz, dx)))
        assert count[j] == len(bonds)
        if len(bonds) >= 2:
            assert p[j] == pytest.approx(np.mean(bonds), abs=1e-12)
        else:
            assert np.isnan(p[j].real)
    r = bed_order(x, z, d, length, fixed=(np.arange(n) < 10).astype(int))
    ok = np.isfinite(p.real) & (np.arange(n) >= 10)
    assert r["grains"] == ok.sum() and r["psi6_local"] == pytest.approx(np.mean(np.abs(p[ok])), rel=1e-12)
    assert r["psi6_global"] == pytest.approx(abs(np.mean(p[ok])), rel=1e-12)
