"""Bed sample (Sec. 2.4): log-normal in phi with an exact sample d50 by volume."""

import numpy as np
import pytest

from saltation import load_scene
from saltation.application.bed import sample_diameters, unsettled_sample
from saltation.laws.sizes import LogNormalPhi, phi_of, volume_median


@pytest.mark.parametrize("sigma", [0.0, 0.1, 0.3, 0.5])
def test_lognormal_phi_sample(sigma):
    d = LogNormalPhi(d50=250e-6, sigma_phi=sigma).sample(1500, np.random.default_rng(7))
    assert volume_median(d) == pytest.approx(250e-6, rel=1e-12)
    # the spread in phi is sigma_phi; the standard error of a 1500-grain standard deviation is
    # sigma / sqrt(2 N) = 1.8 % of sigma, so 10 % is more than five standard errors
    assert np.std(phi_of(d)) == pytest.approx(sigma, rel=0.1, abs=1e-12)


def test_volume_median_of_known_sample():
    # two grains of equal volume share the median at the mid-point of their diameters
    assert volume_median([1.0, 1.0]) == 1.0
    d = np.array([1.0, 2.0])  # volumes 1 and 8: cumulative midpoints 1/18 and 10/18
    assert volume_median(d) == pytest.approx(1.0 + (0.5 - 1 / 18) / (10 / 18 - 1 / 18))


def test_same_seed_same_sample_other_seed_other_sample():
    base = ["grains.count=50", "bed.fixed_count=20", "domain.length=5 mm", "bed.placement_height=10 mm"]
    a = unsettled_sample(load_scene(overrides=base))
    b = unsettled_sample(load_scene(overrides=base))
    c = unsettled_sample(load_scene(overrides=base + ["grains.seed=2"]))
    assert np.array_equal(a.d, b.d) and np.array_equal(a.x, b.x)
    assert not np.array_equal(a.d, c.d)
    assert np.array_equal(sample_diameters(load_scene(overrides=base)), a.d[~a.fixed])
    # placed without overlap, above the fixed row, below the placement height
    m = ~a.fixed
    assert np.all(a.z[m] + a.d[m] / 2 <= 0.01) and np.all(a.z[m] - a.d[m] / 2 >= 125e-6)


def test_a_jittered_fixed_row_changes_the_row_alone_and_is_kept_out_of_the_keys_at_zero():
    """bed.fixed_jitter: the mobile grains' diameters are the same draw (the first stream), each fixed grain is
    raised by a height in [0, jitter], the same for the same seed and another for another; the mobile grains are
    placed above the raised row; at 0 the sample, its key and a member's digest are those of a scene without it."""
    from saltation.application.bed import sample_key
    from saltation.campaign.spec import member_digest

    base = ["grains.count=50", "bed.fixed_count=20", "domain.length=5 mm", "bed.placement_height=10 mm"]
    flat = unsettled_sample(load_scene(overrides=base))
    zero = unsettled_sample(load_scene(overrides=base + ["bed.fixed_jitter=0 um"]))
    rough = unsettled_sample(load_scene(overrides=base + ["bed.fixed_jitter=250 um"]))
    again = unsettled_sample(load_scene(overrides=base + ["bed.fixed_jitter=250 um"]))
    other = unsettled_sample(load_scene(overrides=base + ["bed.fixed_jitter=250 um", "grains.seed=2"]))
    for c in ("x", "z", "d", "fixed"):
        assert np.array_equal(getattr(flat, c), getattr(zero, c))
    m, f = ~rough.fixed, rough.fixed
    assert np.array_equal(rough.d[m], flat.d[m]) and np.array_equal(rough.x[f], flat.x[f])
    assert np.all(flat.z[f] == 0.0) and np.all((rough.z[f] >= 0.0) & (rough.z[f] <= 250e-6))
    assert np.ptp(rough.z[f]) > 125e-6  # 20 uniform draws on [0, 250 um] spread over more than half of it
    assert np.array_equal(rough.z[f], again.z[f]) and not np.array_equal(rough.z[f], other.z[f][: f.sum()])
    assert np.all(rough.z[m] - rough.d[m] / 2 >= 125e-6 + 250e-6)  # above the highest a fixed top can reach
    assert sample_key(load_scene(overrides=base)) == sample_key(load_scene(overrides=base + ["bed.fixed_jitter=0 m"]))
    assert sample_key(load_scene(overrides=base)) != sample_key(load_scene(overrides=base + ["bed.fixed_jitter=1 um"]))
    assert member_digest(load_scene()) == member_digest(load_scene(overrides=["bed.fixed_jitter=0 m"]))
    assert member_digest(load_scene()) != member_digest(load_scene(overrides=["bed.fixed_jitter=1 um"]))


def test_unplaceable_sample_is_refused():
    from saltation import SceneError

    with pytest.raises(SceneError, match="grains.count = 5000: cannot place these grains"):
        unsettled_sample(load_scene(overrides=["grains.count=5000", "bed.placement_height=5 mm"]))


# -- the same sample on every machine ----------------------------------------------------------------

def _reference_power(y: float) -> float:
    """2**y correctly rounded to a double, from 60-digit decimal arithmetic (an independent computation)."""
    import decimal

    ctx = decimal.Context(prec=60)
    return float(ctx.power(decimal.Decimal(2), decimal.Decimal(float(y))))


def test_the_portable_power_is_the_correctly_rounded_one():
    """exp2 of laws/sizes.py (30 digits, exp(y ln 2)) against 2**y at 60 digits: the same double for every value
    of a sample's exponents (a misrounding needs a value within 1e-30 of a midpoint: none in 20,000)."""
    from saltation.laws.sizes import exp2

    y = np.random.default_rng(7).standard_normal(20000) * -0.7
    got = exp2(y)
    want = np.array([_reference_power(v) for v in y])
    assert np.array_equal(got, want)


def test_the_sample_does_not_depend_on_numpy_simd_kernels(tmp_path):
    """The draw in a process whose numpy may use none of its optional SIMD kernels is the draw here, bit for bit
    (numpy's own power would differ between kernels: the shipped bed of an AVX-512 machine did in 61 of 1,500
    diameters)."""
    import os
    import subprocess
    import sys

    import numpy

    code = ("import numpy as np; from saltation import load_scene; from saltation.application.bed import "
            "sample_diameters; np.save(r'%s', sample_diameters(load_scene(overrides=['grains.seed=3'])))"
            % (tmp_path / "d.npy"))
    optional = [f for f, on in numpy._core._multiarray_umath.__cpu_features__.items()
                if on and f in numpy._core._multiarray_umath.__cpu_dispatch__]
    env = dict(os.environ, NPY_DISABLE_CPU_FEATURES=" ".join(optional))
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=120)
    here = sample_diameters(load_scene(overrides=["grains.seed=3"]))
    assert np.array_equal(np.load(tmp_path / "d.npy"), here)


def test_the_volume_median_is_a_fixed_order_computation():
    """volume_median against a plain-Python computation of the same definition (cumulative volume to each
    grain's middle, linear interpolation at one half) with exact fractions for the shares."""
    from fractions import Fraction

    d = np.random.default_rng(2).lognormal(np.log(250e-6), 0.3, 301)
    s = sorted(float(x) for x in d)
    v = [Fraction(x) ** 3 for x in s]
    total = sum(v)
    run = Fraction(0)
    mids = []
    for vi in v:
        mids.append((run + vi / 2) / total)
        run += vi
    k = next(i for i, m in enumerate(mids) if m >= Fraction(1, 2))
    want = s[k - 1] + float((Fraction(1, 2) - mids[k - 1]) / (mids[k] - mids[k - 1])) * (s[k] - s[k - 1])
    assert volume_median(d) == pytest.approx(want, rel=1e-14)  # exact shares vs floating ones: round-off only
