"""Which grains of a still bed the Langevin model reaches at the start: the ignition runs with turbulence.

    python benchmarks/langevin_reach.py [--sigma-phi 0 0.2 0.5] [--seeds 1 2 3] [--shields 0.02]

The Langevin dispersion (``flow.turbulence = "langevin"``, docs/physics.md Sec. 26) gives a grain a fluctuation
only above the lowest half node whose eddy velocity ``l |du/dz|`` exceeds ``cutoff u*`` (default 0.01;
``kernels/turbulence_loops.py: active_from``); inside the bed the wind and the mixing length are nearly zero.
For each bed (the sample's settled bed, from the cache or settled now, as ``saltation bed`` does) this builds
the paper scene's start with the model on (the steady start of Sec. 2.3, grains at rest) and prints the bed
surface z_b, the height from which grains see fluctuations, the mobile grains whose centres lie above it, and
how many of the surface grains (top within 2 d50 of z_b) those are. The start's wind scales with u* and the
cutoff is a fraction of u*, so the height hardly depends on Theta. docs/reproduction.md (Thresholds) quotes it.
"""

from __future__ import annotations

import argparse

import numpy as np

from saltation import load_scene
from saltation.application.bed import bed_for_scene
from saltation.application.build import build_simulation
from saltation.kernels.layout import D, Z
from saltation.kernels.turbulence_loops import active_from


def reach(sigma_phi: float, seed: int, shields: float) -> dict:
    """The start of one bed with the Langevin model: z_b, the lowest height of fluctuations [m], and counts."""
    scene = load_scene(overrides=[f"grains.size.sigma_phi={sigma_phi}", f"grains.seed={seed}",
                                  f"flow.shields={shields}", "flow.turbulence=langevin", "run.progress=false"])
    sim = build_simulation(scene, grains=bed_for_scene(scene, progress=False), progress=False, observers=[])
    law = sim.coupler.laws["turbulence"]
    zlow = active_from(sim.state.u, sim.state.l, sim.dz, sim.nz, law.cutoff * sim.u_star)
    z, d = sim.G[Z, : sim.nm], sim.G[D, : sim.nm]
    above = z > zlow
    surface = z + d / 2 > sim.z_bed - 2 * np.median(d)
    return {"z_b": sim.z_bed, "from": zlow, "above": int(above.sum()), "mobile": int(sim.nm),
            "surface": int(surface.sum()), "surface_above": int((above & surface).sum())}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sigma-phi", type=float, nargs="+", default=[0.0, 0.2, 0.5])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--shields", type=float, default=0.02)
    a = p.parse_args(argv)
    print(f"Theta = {a.shields:g}, flow.turbulence = langevin (cutoff 0.01 u*), the steady start over the settled bed:\n")
    print("| sigma_phi | seed | z_b [mm] | fluctuations from [mm] | mobile grains above | surface grains above |")
    print("|---|---|---|---|---|---|")
    for s in a.sigma_phi:
        for seed in a.seeds:
            r = reach(s, seed, a.shields)
            print(f"| {s:g} | {seed} | {r['z_b'] * 1e3:.2f} | {r['from'] * 1e3:.2f} | {r['above']} of {r['mobile']} "
                  f"({100 * r['above'] / r['mobile']:.1f} %) | {r['surface_above']} of {r['surface']} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
