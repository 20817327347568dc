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


def test_unplaceable_sample_is_refused():
    from saltation import SceneError

    with pytest.raises(SceneError, match="grains.count = 5000: cannot place these grains"):
        unsettled_sample(load_scene(overrides=["grains.count=5000", "bed.placement_height=5 mm"]))
