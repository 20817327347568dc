"""The normal restitution of head-on pairs of every size, at the time steps the defaults give (docs/accuracy.md).

    python benchmarks/restitution_by_size.py [--speed 1.0]

Two equal grains meet head-on in vacuum (no gravity, drag or floor; friction off) at ``--speed`` m/s and the
rebound speed over the approach speed is e_n. For each diameter (50.9 um, the smallest grain of the paper's
sigma_phi = 0.5 sample, to 750 um) and each contact law (Table 1's `linear-spring-dashpot`, whose constant nu_n
makes e_n fall with the pair's mass, and `constant-restitution`, 0.86 for every pair), e_n is printed:

- in closed form (the damped oscillator, ``law.restitution(m_eff)``, where the law has one);
- measured at the step a scene of the sigma_phi = 0.5 paper sample runs at: t_c/10 of its two smallest grains
  (1.72 us with Table 1's law), whatever the pair's size;
- measured at t_c/10 of the pair itself (the step of a monodisperse scene of that size).
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from saltation import build_simulation, load_scene
from saltation.kernels.layout import VX, X
from saltation.kernels.state import Grains

RHO_P = 2700.0
D_MIN = 50.9e-6  # the smallest grain of the paper's sigma_phi = 0.5 sample (docs/scene.md, Time step)
SIZES = (50.9e-6, 80e-6, 125e-6, 250e-6, 500e-6, 750e-6)
VACUUM = ["flow.model=none", "drag.law=none", "domain.gravity=0 m/s^2", "contact.floor=false",
          "run.progress=false", "bed.cache=false", "contact.friction=inf"]


def m_eff(d):
    return 0.5 * RHO_P * math.pi / 6.0 * d**3


def head_on(d, law, dt, v):
    g = Grains(np.array([0.010, 0.010 + d + 1e-7]), np.array([0.05, 0.05]), np.array([d, d]),
               np.array([v / 2, -v / 2]), np.zeros(2), np.zeros(2), np.zeros(2, bool))
    scene = load_scene(overrides=[*VACUUM, f"contact.law={law}", f"run.time_step={dt * 1e6!r} us"])
    sim = build_simulation(scene, grains=g, observers=[], prepare_flow=False, progress=False)
    tc = sim.coupler.contact.collision_time(m_eff(d), d / 4)
    sim.advance(int(math.ceil((4.0 * tc + 1e-7 / v) / sim.dt)) + 10)
    assert sim.G[X, 1] - sim.G[X, 0] > d, "still in contact"
    return (sim.G[VX, 1] - sim.G[VX, 0]) / v, sim.coupler.contact


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--speed", type=float, default=1.0, help="approach speed [m/s] (default 1)")
    a = p.parse_args(argv)
    print("| law | d [um] | e_n closed form | at the sigma_phi = 0.5 scene's step | at t_c/10 of the pair |")
    print("|---|---|---|---|---|")
    for law in ("linear-spring-dashpot", "constant-restitution"):
        probe = build_simulation(load_scene(overrides=[*VACUUM, f"contact.law={law}"]), grains=Grains(
            np.array([0.01]), np.array([0.05]), np.array([D_MIN]), np.zeros(1), np.zeros(1), np.zeros(1),
            np.zeros(1, bool)), observers=[], prepare_flow=False, progress=False).coupler.contact
        dt_scene = 0.1 * probe.collision_time(m_eff(D_MIN), D_MIN / 4)
        for d in SIZES:
            e_scene, c = head_on(d, law, dt_scene, a.speed)
            e_own, _ = head_on(d, law, 0.1 * c.collision_time(m_eff(d), d / 4), a.speed)
            closed = c.restitution(m_eff(d)) if hasattr(c, "restitution") and callable(c.restitution) else \
                float(c.restitution)
            print(f"| {law} | {d * 1e6:.1f} | {closed:.3f} | {e_scene:.3f} (dt = {dt_scene * 1e6:.2f} us) | "
                  f"{e_own:.3f} |")


if __name__ == "__main__":
    main()
