"""Shared helpers: small scenes and simulations built from explicit grains."""

from __future__ import annotations

import numpy as np
import pytest

from saltation import load_scene
from saltation import build_simulation
from saltation.kernels.state import Grains

#: A scene with no wind, no drag, no gravity, no floor: isolated grains in vacuum.
VACUUM = ["flow.model=none", "drag.law=none", "domain.gravity=0 m/s^2", "contact.floor=false",
          "run.progress=false", "bed.cache=false"]


def scene(*overrides):
    return load_scene(overrides=list(overrides))


def grains(x, z, d, vx=None, vz=None, omega=None, fixed=None) -> Grains:
    x = np.atleast_1d(np.asarray(x, float))
    n = x.size
    z0 = np.zeros(n)

    def arr(a, default):
        return default.copy() if a is None else np.atleast_1d(np.asarray(a, float)).copy()

    return Grains(x, arr(z, z0), arr(d, z0), arr(vx, z0), arr(vz, z0), arr(omega, z0),
                  np.zeros(n, bool) if fixed is None else np.atleast_1d(np.asarray(fixed, bool)))


def simulation(g: Grains, *overrides, base=VACUUM, prepare_flow=False, observers=()):
    """A Simulation of explicit grains: ``base`` scene overrides (vacuum by default) plus ``overrides``."""
    return build_simulation(scene(*base, *overrides), grains=g, observers=list(observers), prepare_flow=prepare_flow,
                      progress=False)


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
