"""Speed against error: the numerical settings of a run against a fine reference (the figures of docs/accuracy.md).

    python benchmarks/speed_vs_error.py collisions [-o DIR]
    python benchmarks/speed_vs_error.py runs [-o DIR] [--only NAME ...]
    python benchmarks/speed_vs_error.py report [-o DIR]

``collisions``: a head-on binary collision of the two smallest grains of
the sigma_phi = 0.5 paper sample (d = 50.9 um) at 1 and 5 m/s, for time
steps t_c/5 ... t_c/80 and every integrator; the error in the restitution
coefficient and the contact duration against the closed forms of the
linear spring-dashpot (docs/physics.md), and the largest overlap.

``runs``: the study scene (the paper scene at sigma_phi = 0.3, Theta =
0.04, 4 s, steady window [2 s, 4 s] cut into four 0.5 s blocks) run once per
setting: time step fraction, integrator, flow grid spacing, flow update
interval, neighbour skin. Each run's netCDF and wall time go to DIR.

``report``: for every run, the error against the reference (the finest
setting) in the steady total flux Q, in d50,t and in the flux profile q(z)
(relative L2 over the heights where q > 1 % of its peak), beside the wall
time; the statistical noise of Q and d50,t from the spread of the four
block averages (standard error of their mean), so that a difference below
it is not called an error; a table (``DIR/report.md``) and a figure of wall
time against error (``DIR/speed_vs_error.png``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

STUDY = [
    "grains.size.sigma_phi=0.3",
    "flow.shields=0.04",
    "run.duration=4 s",
    'output.windows.steady=["2 s", "end"]',
    'output.windows.b1=["2 s", "2.5 s"]',
    'output.windows.b2=["2.5 s", "3 s"]',
    'output.windows.b3=["3 s", "3.5 s"]',
    'output.windows.b4=["3.5 s", "end"]',
    "output.checkpoint_interval=0 s",
    "run.progress=false",
]

# name: overrides on top of STUDY. "reference" is the finest setting of every knob.
SETTINGS = {
    "reference": ["run.time_step=0.025", "flow.update_interval=1", "output.sample_interval=1"],
    "dt=tc/5": ["run.time_step=0.2", "flow.update_interval=1"],
    "dt=tc/10": ["run.time_step=0.1", "flow.update_interval=1"],
    "dt=tc/20": ["run.time_step=0.05", "flow.update_interval=1"],
    "dt=tc/10, flow every 10": ["run.time_step=0.1", "flow.update_interval=10", "output.sample_interval=10"],
    "dt=tc/10, flow every 50": ["run.time_step=0.1", "flow.update_interval=50", "output.sample_interval=10"],
    "dt=tc/20, flow every 10": ["run.time_step=0.05", "flow.update_interval=10", "output.sample_interval=10"],
    "dt=tc/10, velocity-verlet, flow every 10": ["run.time_step=0.1", "run.integrator=velocity-verlet",
                                                 "flow.update_interval=10", "output.sample_interval=10"],
    "dt=tc/10, dz=0.4 mm, flow every 10": ["run.time_step=0.1", "flow.grid_spacing=0.4 mm",
                                           "flow.update_interval=10", "output.sample_interval=10"],
}


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name).strip("_")


# ---------------------------------------------------------------- collisions
def collisions(out: Path):
    from saltation import build_simulation, load_scene
    from saltation.application.bed import sample_diameters
    from saltation.application.compose import checked_time_step
    from saltation.kernels import loops
    from saltation.kernels.state import Grains

    d_all = np.sort(sample_diameters(load_scene(None, ["grains.size.sigma_phi=0.5"])))
    pairs = {"two smallest (sigma_phi = 0.5 sample)": (float(d_all[0]), float(d_all[1])),
             "two 250 um grains": (250e-6, 250e-6)}
    rows = []

    def collide(d1, d2, v, frac, integ, phase):
        base = ["flow.model=none", "drag.law=none", "domain.gravity=0 m/s^2", "contact.floor=false",
                "bed.fixed_count=0", f"run.time_step={frac}", f"run.integrator={integ}", "run.progress=false",
                "run.max_overlap=10", "contact.friction=inf"]
        scene = load_scene(None, base)
        dt = checked_time_step(scene, scene.laws["contact"], min(d1, d2))[0]
        gap = (3.0 + phase) * v * dt  # contact starts between steps 3 and 4, at a chosen phase
        g = Grains(np.array([0.010, 0.010 + 0.5 * (d1 + d2) + gap]), np.array([0.05, 0.05]),
                   np.array([d1, d2]), np.array([v / 2, -v / 2]), np.zeros(2), np.zeros(2), np.zeros(2, bool))
        sim = build_simulation(scene, grains=g, observers=[], progress=False)
        assert sim.dt == dt
        law = sim.coupler.contact
        m1, m2 = sim.G[loops.M, 0], sim.G[loops.M, 1]
        m_eff = m1 * m2 / (m1 + m2)
        tc = law.collision_time(m_eff)
        t_in = t_out = None
        dmax = 0.0
        prev = -gap
        for _ in range(int(4 * tc / sim.dt) + 20):
            sim.advance(1)
            G = sim.G
            delta = 0.5 * (d1 + d2) - (G[loops.X, 1] - G[loops.X, 0])
            dmax = max(dmax, delta)
            if prev <= 0 < delta and t_in is None:
                t_in = sim.time - sim.dt * delta / (delta - prev)
            if prev > 0 >= delta and t_in is not None and t_out is None:
                t_out = sim.time - sim.dt * (-delta) / (prev - delta)
            prev = delta
        e = (sim.G[loops.VX, 1] - sim.G[loops.VX, 0]) / v
        return e, law.restitution(m_eff), (t_out - t_in) / tc - 1, dmax / min(d1, d2)

    for label, (d1, d2) in pairs.items():
        for integ in ("position-verlet", "velocity-verlet", "symplectic-euler"):
            for frac in (0.2, 0.1, 0.05, 0.025, 0.0125):
                for v in (1.0, 5.0):
                    res = [collide(d1, d2, v, frac, integ, ph) for ph in (0.0, 0.25, 0.5, 0.75)]
                    e_exact = res[0][1]
                    r = {"pair": label, "d1": d1, "d2": d2, "integrator": integ, "fraction": frac, "speed": v,
                         "e_exact": e_exact, "e_abs_error": max(abs(x[0] - e_exact) for x in res),
                         "duration_error": max(abs(x[2]) for x in res),
                         "max_overlap_over_dmin": max(x[3] for x in res)}
                    rows.append(r)
                    print(f"{label[:12]:12s} {integ:17s} dt=tc/{1 / frac:<5g} v={v:g} m/s  e = {e_exact:.3f} "
                          f"+- {r['e_abs_error']:.1e}  |duration err| {r['duration_error']:.1e}  "
                          f"max overlap {r['max_overlap_over_dmin']:.3f} d", flush=True)
    out.mkdir(parents=True, exist_ok=True)
    (out / "collisions.json").write_text(json.dumps(rows, indent=1))


# ---------------------------------------------------------------- runs
def runs(out: Path, only=None):
    from saltation import load_scene
    from saltation import build_simulation
    from saltation.io.netcdf import write_dataset

    out.mkdir(parents=True, exist_ok=True)
    for name, ov in SETTINGS.items():
        if only and name not in only:
            continue
        path = out / f"{_slug(name)}.nc"
        meta = out / f"{_slug(name)}.json"
        if path.exists() and meta.exists():
            print(f"{name}: done before", flush=True)
            continue
        scene = load_scene(None, STUDY + ov)
        t0 = time.perf_counter()
        sim = build_simulation(scene, observers=None, progress=False)
        t1 = time.perf_counter()
        ds = sim.run()
        wall = time.perf_counter() - t0
        write_dataset(ds, path)
        info = {"name": name, "overrides": ov, "wall_s": wall, "run_s": sim.timings.get("run", wall - (t1 - t0)),
                "steps": sim.step, "dt": sim.dt, "rebuilds": int(ds.attrs.get("neighbour_rebuilds", -1))}
        meta.write_text(json.dumps(info, indent=1))
        print(f"{name}: {sim.step} steps, {wall:.0f} s wall, {info['run_s'] / sim.step * 1e6:.1f} us/step",
              flush=True)


# ---------------------------------------------------------------- report
def _metrics(ds):
    sel = ds["total_flux"].sel
    q = float(sel(window="steady"))
    d50 = float(ds["d50_transport"].sel(window="steady"))
    blocks = [b for b in ("b1", "b2", "b3", "b4") if b in ds["window"].values]
    qb = np.array([float(sel(window=b)) for b in blocks])
    db = np.array([float(ds["d50_transport"].sel(window=b)) for b in blocks])
    prof = ds["flux_profile"].sel(window="steady").values
    pb = np.array([ds["flux_profile"].sel(window=b).values for b in blocks])
    return {"Q": q, "d50": d50, "Q_se": qb.std(ddof=1) / math.sqrt(len(qb)),
            "d50_se": db.std(ddof=1) / math.sqrt(len(db)), "z": ds["z"].values, "q": prof,
            "q_se": pb.std(axis=0, ddof=1) / math.sqrt(len(pb))}


def report(out: Path):
    import xarray as xr

    res = {}
    for name in SETTINGS:
        path = out / f"{_slug(name)}.nc"
        meta = out / f"{_slug(name)}.json"
        if not (path.exists() and meta.exists()):
            continue
        with xr.open_dataset(path) as ds:
            m = _metrics(ds.load())
        m.update(json.loads(meta.read_text()))
        res[name] = m
    if "reference" not in res:
        sys.exit("no reference run yet")
    ref = res["reference"]
    zr, qr = ref["z"], ref["q"]
    lines = ["| setting | steps | wall [s] | us/step | Q [m^2/s] | dQ/Q | d50,t [um] | d d50,t / d50,t | q(z) L2 error |",
             "|---|---|---|---|---|---|---|---|---|"]
    pts = []
    for name, m in res.items():
        qi = np.interp(zr, m["z"], m["q"])
        mask = qr > 0.01 * qr.max()
        l2 = float(np.sqrt(np.sum((qi - qr)[mask] ** 2) / np.sum(qr[mask] ** 2)))
        dq = m["Q"] / ref["Q"] - 1
        dd = m["d50"] / ref["d50"] - 1
        m.update(dQ=dq, dd50=dd, l2=l2)
        lines.append(f"| {name} | {m['steps']} | {m['wall_s']:.0f} | {m['run_s'] / m['steps'] * 1e6:.1f} | "
                     f"{m['Q']:.3e} | {dq:+.3f} | {m['d50'] * 1e6:.1f} | {dd:+.3f} | {l2:.3f} |")
        if name != "reference":
            pts.append((name, m["wall_s"], abs(dq), abs(dd), l2))
    noise_q = ref["Q_se"] / ref["Q"]
    noise_d = ref["d50_se"] / ref["d50"]
    mask = qr > 0.01 * qr.max()
    noise_p = float(np.sqrt(np.sum(ref["q_se"][mask] ** 2) / np.sum(qr[mask] ** 2)))
    lines += ["", f"Statistical noise of the reference (standard error of the mean of four 0.5 s block "
                  f"averages of the 2 s steady window): Q {noise_q:.3f} (relative), d50,t {noise_d:.3f} (relative), "
                  f"q(z) {noise_p:.3f} (relative L2). "
                  f"Differences between two runs have about sqrt(2) times this noise."]
    cpath = out / "collisions.json"
    if cpath.exists():
        rows = json.loads(cpath.read_text())
        lines += ["", "Binary head-on collisions (largest error over four contact phases; e exact from the closed form):",
                  "", "| pair | integrator | dt | e exact | abs. error in e, 1 m/s | 5 m/s | duration error | largest overlap / d |",
                  "|---|---|---|---|---|---|---|---|"]
        keyed = {(r["pair"], r["integrator"], r["fraction"], r["speed"]): r for r in rows}
        for (pair, integ, frac, v), r in keyed.items():
            if v != 1.0:
                continue
            r5 = keyed[(pair, integ, frac, 5.0)]
            lines.append(f"| {pair} | {integ} | t_c/{1 / frac:g} | {r['e_exact']:.3f} | {r['e_abs_error']:.3f} | "
                         f"{r5['e_abs_error']:.3f} | {max(r['duration_error'], r5['duration_error']):.3f} | "
                         f"{r5['max_overlap_over_dmin']:.2f} |")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), sharey=True)
    for ax, k, label, noise in zip(axes, (2, 3, 4), ("|dQ/Q|", "|d d50,t / d50,t|", "q(z) relative L2 error"),
                                   (noise_q, noise_d, noise_p)):
        for name, wall, *errs in pts:
            ax.scatter(errs[k - 2], wall, zorder=3)
            ax.annotate(name, (errs[k - 2], wall), fontsize=7, xytext=(3, 3), textcoords="offset points")
        if noise is not None:
            ax.axvspan(0, math.sqrt(2) * noise, color="0.9", label="noise (sqrt 2 x SE)", zorder=0)
            ax.legend(fontsize=8)
        ax.set_xlabel(f"{label} against the reference")
    axes[0].set_ylabel("wall time of the 4 s run [s]")
    fig.suptitle("Speed against error: paper scene at sigma_phi = 0.3, Theta = 0.04")
    fig.tight_layout()
    fig.savefig(out / "speed_vs_error.png", dpi=130)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["collisions", "runs", "report"])
    p.add_argument("-o", "--out", default="runs/speed_vs_error")
    p.add_argument("--only", nargs="*", default=None)
    a = p.parse_args(argv)
    out = Path(a.out)
    {"collisions": lambda: collisions(out), "runs": lambda: runs(out, a.only), "report": lambda: report(out)}[a.what]()


if __name__ == "__main__":
    main()
