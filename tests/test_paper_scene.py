"""The full paper scene (5 s, 1600 grains): behind the ``slow`` marker, run with ``pytest -m slow``."""

import numpy as np
import pytest

from saltation import build_simulation, load_scene


@pytest.mark.slow
def test_paper_default_scene_transports_fine_grains():
    ds = build_simulation(load_scene(overrides=["run.progress=false"])).run()
    q = float(ds["total_flux"].sel(window="steady"))
    assert q > 0
    # the paper's finding: transport is finer than the bed for sigma_phi = 0.5
    assert float(ds["d50_transport"].sel(window="steady")) < float(ds["d50_bed"])
    # the wind has been slowed by the grains
    u = ds["wind_speed"].values
    assert u[-1, -1] < u[0, -1]
    assert np.all(np.isfinite(u))
