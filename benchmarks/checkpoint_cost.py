"""What one checkpoint costs: the state written (dense, as before, against the sparse accumulators) and the partial
output's Eq. 15 profile (height by height, as before, against all heights at once), on a run of many windows.

    python benchmarks/checkpoint_cost.py [--campaign cessation] [--member -1] [--spinup 0.3] [--repeats 5]
    python benchmarks/checkpoint_cost.py --member 17 --checkpoint results/cessation/runs/<digest>.nc.checkpoints/checkpoint_<step>.npz

The scene is a member of a shipped campaign (default: the last of ``cessation``, whose 22 output windows make the
per-height accumulators Qz 22 x 1,500 x 1,001), spun up ``--spinup`` s into transport (the state cached as
``benchmarks/common.py: simulation_at`` caches it), or put in the state of ``--checkpoint``, a checkpoint of a run
of that member (late in a run most windows hold flux, some are not sampled yet: the state a short spin-up cannot
give). Each way is timed ``--repeats`` times, alternating, on that one state: the state written as the checkpoint
writes it (fsync included) and ``flux_outputs``, the Eq. 14-15 outputs the partial output file holds, against the
per-height loop it had before. Printed are the medians, the file sizes and whether the two ways give the same
numbers (the state read back, every output of ``flux_outputs``) bit for bit.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from saltation.campaign.spec import load_campaign
from saltation.core.atomic import write_atomic
from saltation.io import checkpoint
from saltation.kernels.layout import D
from saltation.observe.fluxes import flux_outputs

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import simulation_at  # noqa: E402


def d50_transport_scalar(d, q) -> float:
    """Eq. 15 of one column as observe/fluxes.py computed it before (an argsort and a few numpy calls per call)."""
    total = q.sum()
    if not total > 0:
        return float("nan")
    order = np.argsort(d, kind="stable")
    c = np.cumsum(q[order])
    k = int(np.argmax(c >= 0.5 * total)) if c[-1] >= 0.5 * total else d.size - 1
    return float(d[order][k])


def flux_outputs_height_by_height(Qg, Qz, d, wtime):
    """flux_outputs as it was: Eq. 15 at each height of each window, one column at a time (d50_transport_scalar)."""
    out = flux_outputs(Qg, Qz[:, :, :0], d, wtime)  # every output but the profile (no heights)
    T = np.asarray(wtime, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(T > 0, 1.0 / np.where(T > 0, T, 1.0), np.nan)
    profile_g = Qz * inv[:, None, None]
    out["flux_profile"] = profile_g.sum(axis=1)
    d50z = np.full((len(T), Qz.shape[2]), np.nan)
    for w in range(len(T)):
        for j in range(Qz.shape[2]):
            col = profile_g[w, :, j]
            if np.any(col != 0):
                d50z[w, j] = d50_transport_scalar(d, col)
    out["d50_transport_profile"] = d50z
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--campaign", default="cessation")
    p.add_argument("--member", type=int, default=-1, help="index of the member (default the last)")
    p.add_argument("--spinup", type=float, default=0.3, help="seconds of transport before the timing")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--checkpoint", type=Path, default=None, help="a checkpoint of a run of the member to start from")
    a = p.parse_args(argv)
    member = load_campaign(a.campaign).members[a.member]
    if a.checkpoint is None:
        sim = simulation_at("transport", spinup=a.spinup, scene=member.scene)
    else:
        sim = simulation_at("static", scene=member.scene)
        with np.load(a.checkpoint) as z:
            sim.restore(checkpoint.unpack({k: z[k] for k in z.files}))
    state = sim.state_arrays()
    nm = sim.mobile_count
    d = sim.user_rows([D])[0, :nm]
    sampled = int(np.sum(sim.wtime > 0))
    print(f"{member.label}: Qz {sim.Qz.shape}, {np.count_nonzero(sim.Qz) / sim.Qz.size:.2%} non-zero, "
          f"t = {sim.time:.2f} s, {sampled} of {len(sim.wtime)} windows sampled")
    times = {"dense state": [], "sparse state": [], "flux_outputs by height": [], "flux_outputs now": []}
    with tempfile.TemporaryDirectory() as tmp:
        dense, sparse = Path(tmp) / "dense.npz", Path(tmp) / "sparse.npz"
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            write_atomic(dense, lambda fh: np.savez(fh, **sim.state_arrays()))
            times["dense state"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            write_atomic(sparse, lambda fh: np.savez(fh, **checkpoint.pack(sim.state_arrays())))
            times["sparse state"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            ref = flux_outputs_height_by_height(sim.Qg, sim.Qz, d, sim.wtime)
            times["flux_outputs by height"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            new = flux_outputs(sim.Qg, sim.Qz, d, sim.wtime)
            times["flux_outputs now"].append(time.perf_counter() - t0)
        with np.load(sparse) as z:
            back = checkpoint.unpack({k: z[k] for k in z.files})
        same_state = sorted(back) == sorted(state) and all(back[k].tobytes() == np.asarray(state[k]).tobytes()
                                                            for k in state)
        sizes = dense.stat().st_size, sparse.stat().st_size
    same_profile = sorted(ref) == sorted(new) and all(np.asarray(ref[k]).tobytes() == np.asarray(new[k]).tobytes()
                                                      for k in ref)
    for name, ts in times.items():
        print(f"{name:>18}: {statistics.median(ts) * 1e3:8.1f} ms (median of {len(ts)})")
    print(f"files: dense {sizes[0] / 1e6:.1f} MB, sparse {sizes[1] / 1e6:.1f} MB; the sparse state read back "
          f"{'is' if same_state else 'is NOT'} the state bit for bit; the outputs of flux_outputs "
          f"{'are' if same_profile else 'are NOT'} the same bit for bit")
    return 0 if same_state and same_profile else 1


if __name__ == "__main__":
    sys.exit(main())
