"""DEM only, side by side with LAMMPS: the same grains, contact law, time step and skin.

    python benchmarks/lammps_compare.py [--steps 3000] [--repeats 5] [--lammps-python PATH] [--sleep]

LAMMPS lives in its own environment, never in this package's dependencies::

    python3 -m venv /work/venv-lammps && /work/venv-lammps/bin/pip install "lammps[mpi]" numpy

The scene is the paper's settled bed (1500 mobile + 100 fixed grains,
sigma_phi = 0.5) with no wind and no drag, reduced gravity, no floor and no
friction cap, as LAMMPS' GRANULAR package states the same law:

    pair_style granular
    pair_coeff * * hooke k nu_n damping velocity tangential linear_nohistory nu_t/nu_n 1e30
    fix nve/sphere (mobile grains), fix enforce2d, neighbor skin 100 um bin

(normal force k delta + nu_n ddelta, tangential -nu_t v_t, both as in Sec. 2.2;
LAMMPS' plane is x-y, so our z is its y; masses are set grain by grain to
rho_p pi d^3/6, 3D spheres as in the paper). dt = 0.05 t_c of the smallest
grain in both. Each side runs ``--steps`` steps ``--repeats`` times from the
same state, one core; the medians of the process CPU time per step are
compared. docs/performance.md quotes ``--steps 3000 --repeats 5``.

``--sleep`` runs our side with sleeping grains (``run.sleep.enabled = true``, its defaults; LAMMPS has no such
option, so it does the whole work): the bed is at rest, so after ``run.sleep.steps`` quiet steps every mobile grain
sleeps and the rest of each repeat costs only the list check of the held grains. Printed beside it: the share of
the mobile grains awake at the end of the last repeat.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

DEM_ONLY = ["flow.model=none", "drag.law=none", "contact.floor=false", "contact.friction=inf", "run.progress=false"]

LAMMPS_SCRIPT = r'''
import json, sys, time, statistics
from lammps import lammps
cfg = json.load(open(sys.argv[1]))
lmp = lammps(cmdargs=["-log", "none", "-screen", "none"])
cmds = f"""
units si
dimension 2
atom_style sphere
boundary p f p
comm_modify vel yes
read_data {cfg['data']}
include {cfg['masses']}
group fixed type 2
group mobile type 1
pair_style granular
pair_coeff * * hooke {cfg['k']} {cfg['nu_n']} damping velocity tangential linear_nohistory {cfg['x_t']} 1e30
neighbor {cfg['skin']} bin
neigh_modify delay 0 every 1 check yes exclude group fixed fixed
fix integrate mobile nve/sphere
fix gravity mobile gravity {cfg['g']} vector 0 -1 0
fix plane all enforce2d
timestep {cfg['dt']}
thermo 0
run 0
"""
for line in cmds.strip().splitlines():
    lmp.command(line)
import numpy as np
f = np.ctypeslib.as_array(lmp.gather_atoms("f", 1, 3)).reshape(-1, 3)  # ordered by atom id
forces = [f[:, 0].tolist(), f[:, 1].tolist()]  # at the start: LAMMPS y is our z
lmp.command("run 10")
times = []
for _ in range(cfg["repeats"]):
    c0 = time.process_time()
    lmp.command(f"run {cfg['steps']} pre no post no")
    times.append(time.process_time() - c0)
print(json.dumps({"cpu_s": times, "version": lmp.version(), "natoms": lmp.get_natoms(), "forces": forces}))
'''


def write_lammps_inputs(G, n, nm, Lx, rho_p, folder: Path):
    from saltation.kernels import loops

    x, z, d = G[loops.X], G[loops.Z], G[loops.D]
    ylo, yhi = float(z.min() - d.max()), float(z.max() + 0.05)
    lines = ["saltation bed for LAMMPS (our z is LAMMPS y)", "", f"{n} atoms", "2 atom types", "",
             f"0 {float(Lx)!r} xlo xhi", f"{ylo!r} {yhi!r} ylo yhi", "-0.5e-3 0.5e-3 zlo zhi", "", "Atoms # sphere", ""]
    for i in range(n):
        typ = 1 if i < nm else 2
        rho = rho_p
        lines.append(f"{i + 1} {typ} {float(d[i])!r} {float(rho)!r} {float(x[i])!r} {float(z[i])!r} 0.0")
    (folder / "bed.data").write_text("\n".join(lines) + "\n")
    masses = [f"set atom {i + 1} mass {float(rho_p * np.pi / 6 * d[i] ** 3)!r}" for i in range(n)]
    (folder / "masses.in").write_text("\n".join(masses) + "\n")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--lammps-python", default=os.environ.get("SALTATION_LAMMPS_PYTHON",
                                                             "/work/venv-lammps/bin/python"))
    p.add_argument("--json", default=None)
    p.add_argument("--sleep", action="store_true", help="our side with sleeping grains (run.sleep.enabled = true)")
    a = p.parse_args(argv)

    from saltation import load_scene
    from saltation.bench import _machine
    from saltation.kernels import loops
    from saltation import build_simulation

    scene = load_scene(None, DEM_ONLY + (["run.sleep.enabled=true"] if a.sleep else []))
    sim = build_simulation(scene, observers=[], progress=False)
    G0 = sim.G.copy()
    cp = sim.coupler.contact
    res = {"machine": _machine(), "steps": a.steps, "repeats": a.repeats, "grains": sim.n, "dt": sim.dt}

    # ours: process CPU time of the compiled steps, each repeat from the same state
    F0 = sim.G[[loops.FX, loops.FZ]].copy()  # forces at the start (contacts + reduced gravity)
    sim.advance(10)
    ours = []
    for _ in range(a.repeats):
        sim.G[...] = G0
        sim.G[loops.ZREF] = sim.G[loops.Z] + 1e6
        sim.step = 0
        c0 = time.process_time()
        sim.advance(a.steps)
        ours.append(time.process_time() - c0)
    res["saltation_us_per_step"] = statistics.median(ours) / a.steps * 1e6
    res["sleep"] = bool(a.sleep)
    if a.sleep:
        res["awake_fraction_end"] = float(sim.awake_fraction())

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_lammps_inputs(G0, sim.n, sim.nm, scene.si["domain.length"], scene.si["grains.density"], tmp)
        cfg = {"data": str(tmp / "bed.data"), "masses": str(tmp / "masses.in"), "k": cp.stiffness,
               "nu_n": cp.normal_damping, "x_t": cp.tangential_damping / cp.normal_damping,
               "skin": scene.si["run.skin"], "g": float(sim.sp[loops.SP_G]), "dt": float(sim.dt), "steps": a.steps,
               "repeats": a.repeats}
        (tmp / "cfg.json").write_text(json.dumps(cfg))
        (tmp / "run_lammps.py").write_text(LAMMPS_SCRIPT)
        lpy = Path(a.lammps_python)
        env = dict(os.environ, OMP_NUM_THREADS="1",
                   LD_LIBRARY_PATH=str(lpy.absolute().parent.parent / "lib") + ":" + os.environ.get("LD_LIBRARY_PATH", ""))
        if not lpy.exists():
            print(f"no LAMMPS environment at {lpy}; see the module docstring", file=sys.stderr)
            res["lammps"] = None
        else:
            r = subprocess.run([str(lpy), str(tmp / "run_lammps.py"), str(tmp / "cfg.json")], env=env,
                               capture_output=True, text=True)
            if r.returncode != 0:
                raise SystemExit(f"LAMMPS failed:\n{r.stderr[-3000:]}")
            out = json.loads(r.stdout.strip().splitlines()[-1])
            res["lammps_version"] = out["version"]
            fl = np.array(out["forces"])[:, : sim.nm]
            fo = F0[:, : sim.nm]
            res["force_max_rel_diff"] = float(np.abs(fl - fo).max() / np.abs(fo).max())
            res["lammps_us_per_step"] = statistics.median(out["cpu_s"]) / a.steps * 1e6
            res["speedup"] = res["lammps_us_per_step"] / res["saltation_us_per_step"]
    print(f"DEM only, {sim.n} grains, dt = {sim.dt:.3g} s, {a.steps} steps x {a.repeats}, one core "
          f"({res['machine']['cpu']}):")
    print(f"  saltation{' with sleeping grains' if a.sleep else ''}: {res['saltation_us_per_step']:.1f} us/step "
          f"({res['saltation_us_per_step'] * 1e3 / sim.n:.1f} ns/grain-step)"
          + (f"; {res['awake_fraction_end']:.0%} of the mobile grains awake at the end" if a.sleep else ""))
    if res.get("lammps_us_per_step"):
        print(f"  LAMMPS {res['lammps_version']}: {res['lammps_us_per_step']:.1f} us/step "
              f"({res['lammps_us_per_step'] * 1e3 / sim.n:.1f} ns/grain-step); saltation is "
              f"{res['speedup']:.2f}x faster")
        print(f"  same law: the initial forces on the mobile grains agree to {res['force_max_rel_diff']:.1e} "
              "of the largest")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return res


if __name__ == "__main__":
    main()
