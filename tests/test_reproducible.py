"""What reproduces bit for bit across machines (docs/reproduction.md, "Bit for bit, and where not").

The compiled step is specialised by numba for the CPU it runs on (LLVM's host target). Without fast-math LLVM
neither reassociates nor contracts floating-point operations, so the step's arithmetic is the same on any
x86-64: a run compiled for the host (here with AVX2 and FMA) and one compiled for the generic x86-64 target
(SSE2 only) give the same bits. The size draw no longer depends on numpy's CPU-specific kernels
(tests/test_sizes.py). What stays machine-specific is what calls the C library's transcendental functions
(exp and log in the Langevin model, in the normal draws' tails): the same glibc gives the same bits on every
CPU with FMA, which is every x86-64-v3 machine, but another libm may not.
"""

import os
import subprocess
import sys

import numpy as np
import pytest

SCENE = ["grains.count=40", "bed.fixed_count=20", "domain.length=5 mm", "bed.cache=false", "bed.placement_height=5 mm",
         "run.progress=false", "bed.max_settle_time=0.5 s", "bed.min_settle_time=0.01 s", "flow.shields=0.3",
         "run.duration=5 ms", "output.checkpoint_interval=0 s", "grains.size.sigma_phi=0.5"]

RUN = """
import sys, numpy as np
from saltation import load_scene, build_simulation
sim = build_simulation(load_scene(overrides=sys.argv[2:]), progress=False)
ds = sim.run()
g = sim.grains()
np.savez(sys.argv[1], x=g.x, z=g.z, vx=g.vx, vz=g.vz, omega=g.omega, u=sim.wind, q=ds.total_flux.values,
         d=g.d, key=np.array(sim.module.COMPOSITION_KEY))
"""


def _run(tmp_path, name, env_extra):
    out = tmp_path / f"{name}.npz"
    env = dict(os.environ, SALTATION_CACHE=str(tmp_path / f"cache-{name}"), NUMBA_CACHE_DIR=str(tmp_path / name),
               **env_extra)
    r = subprocess.run([sys.executable, "-c", RUN, str(out), *SCENE], env=env, capture_output=True, text=True,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    return np.load(out)


@pytest.mark.slow
def test_the_step_compiled_for_a_generic_x86_64_gives_the_bits_of_the_host_step(tmp_path):
    """Settling and 5 ms of transport under a strong wind, compiled twice from scratch: for this CPU and for
    the generic x86-64 target (NUMBA_CPU_NAME=generic). Every grain's state, the wind and the flux agree
    exactly, so the compiled arithmetic does not depend on the instructions the CPU offers."""
    host = _run(tmp_path, "host", {})
    generic = _run(tmp_path, "generic", {"NUMBA_CPU_NAME": "generic"})
    assert np.any(host["vx"] != 0.0) and np.isfinite(host["q"][0]) and host["q"][0] != 0.0  # the whole-run window
    for k in ("x", "z", "vx", "vz", "omega", "u", "q", "d"):
        assert np.array_equal(host[k], generic[k], equal_nan=True), k  # the steady window is empty (NaN) in 5 ms
