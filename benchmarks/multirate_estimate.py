"""What a multirate step could gain on the paper bed: the contacts' own time scales against the time step.

    python benchmarks/multirate_estimate.py [--bed FILE] [--set KEY=VALUE ...]

The time step is t_c/10 of a collision of two of the *smallest* grains (docs/scene.md, Time step). A
multirate scheme (r-RESPA over force groups, or block time steps per grain) would give each contact the step
of its own collision time instead. This estimate takes every pair of the settled bed within 5 % of contact
(the shipped paper bed, sigma_phi = 0.5, or ``--bed``), its collision time t_c of the scene's contact law
(``collision_time`` with the pair's effective mass and radius; a fixed grain of infinite mass), and puts it
on level L = floor(log2(t_c / t_c,min)): a step 2^L times the present one keeps its t_c/10. Printed:

- the share of pairs on each level;
- the contact work per present step, relative to now, if each pair were evaluated every 2^L steps (ideal
  force splitting, no overhead);
- the grains' integration work, each grain at the finest level of its pairs;
- both with the levels capped at 1, 2 and 3 (an outer step of 2, 4 or 8 present steps): the outer step of
  a damped, non-smooth contact scheme is limited by resonance, and an estimate that needs an outer step of
  8 would not survive it.

It counts work, not time: it leaves out the list of each level, the synchronisation of the levels, and the
grains in the air (a free flight costs little either way). docs/performance.md (Fewer steps) quotes it.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import xarray as xr

from saltation import load_scene
from saltation.application.bed import bed_for_scene


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--bed", default=None, help="a bed file (default: the scene's bed, the shipped one)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    a = p.parse_args(argv)
    scene = load_scene(overrides=a.overrides)
    law = scene.laws["contact"]
    rho = scene.si["grains.density"]
    lx = scene.si["domain.length"]
    if a.bed:
        b = xr.open_dataset(a.bed)
        x, z, d, fixed = b.x.values, b.z.values, b.d.values, b.fixed.values.astype(bool)
    else:
        g = bed_for_scene(scene, progress=False)
        x, z, d, fixed = g.x, g.z, g.d, g.fixed.astype(bool)
    m = np.where(fixed, np.inf, rho * math.pi / 6 * d**3)
    pairs = []
    for i in range(len(d)):
        dx = (x - x[i] + 0.5 * lx) % lx - 0.5 * lx
        r = np.hypot(dx, z - z[i])
        close = (r < 1.05 * 0.5 * (d + d[i])) & (np.arange(len(d)) > i) & ~(fixed & fixed[i])
        pairs += [(i, j) for j in np.flatnonzero(close)]
    pairs = np.array(pairs)
    i, j = pairs[:, 0], pairs[:, 1]
    m_eff = 1.0 / (1.0 / m[i] + 1.0 / m[j])
    tc = np.array([law.collision_time(me, 0.5 * di * dj / (di + dj)) for me, di, dj in zip(m_eff, d[i], d[j])])
    dmin = d.min()
    tc_min = law.collision_time(rho * math.pi / 6 * dmin**3 / 2, 0.5 * dmin)
    ratio = tc / tc_min
    level = np.floor(np.log2(ratio)).astype(int)
    grain = np.full(len(d), level.max())
    np.minimum.at(grain, i, level)
    np.minimum.at(grain, j, level)
    mobile = ~fixed
    print(f"{len(pairs)} pairs within 5 % of contact; t_c / t_c,min: min {ratio.min():.2f}, median "
          f"{np.median(ratio):.2f}, max {ratio.max():.2f}")
    for L in range(level.max() + 1):
        print(f"  level {L} (step {2 ** L}x): {np.mean(level == L):6.1%} of the pairs, "
              f"{np.mean(grain[mobile] == L):6.1%} of the mobile grains")
    print(f"ideal: contact work {np.mean(2.0 ** -level):.3f} of now, grain integration {np.mean(2.0 ** -grain[mobile]):.3f}")
    for cap in (1, 2, 3):
        lc, gc = np.minimum(level, cap), np.minimum(grain, cap)
        print(f"levels capped at {cap} (outer step {2 ** cap}x): contact work {np.mean(2.0 ** -lc):.3f}, "
              f"grain integration {np.mean(2.0 ** -gc[mobile]):.3f}")


if __name__ == "__main__":
    main()
