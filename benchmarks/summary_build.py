"""The summary of a kept folder of records built by two source trees, side by side: before/after ratio.

    python benchmarks/summary_build.py --before REV [--after REV] [--folder results/paper] [--rounds 5]

Each round builds the summary of ``--folder`` (``campaign/summary.py: build_summary``, as a fresh clone's first
``saltation campaign tables`` does: no summary.nc, an empty user cache) once in each tree, each in its own process
(``PYTHONPATH=<tree>/src``), the two alternating so that a change in the machine's load hits both alike. The time is
the build's own (imports excluded). Reported: per tree the median over the rounds and the spread, and the ratio
after/before; each round's pair checked to give identical summaries. A revision is checked out into a temporary git
worktree (``compare_revisions.py: tree_of``); a path to a source tree is used as it is.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from compare_revisions import ROOT, tree_of

CHILD = """
import sys, tempfile, time, os
os.environ["SALTATION_CACHE"] = tempfile.mkdtemp()
from saltation.campaign.summary import build_summary, save_summary
t = time.perf_counter()
ds = build_summary(sys.argv[1])
print(time.perf_counter() - t)
save_summary(ds, sys.argv[2])
"""


def build(tree: Path, folder: Path, out: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    r = subprocess.run([sys.executable, "-c", CHILD, str(folder), str(out)], env=env, capture_output=True, text=True,
                       timeout=3600, check=True)
    return float(r.stdout.split()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--before", required=True)
    p.add_argument("--after", default=str(ROOT))
    p.add_argument("--folder", type=Path, default=ROOT / "results" / "paper")
    p.add_argument("--rounds", type=int, default=5)
    a = p.parse_args(argv)
    import xarray as xr

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        trees = {"before": tree_of(a.before, tmp), "after": tree_of(a.after, tmp)}
        times = {k: [] for k in trees}
        for r in range(a.rounds):
            for k, tree in trees.items():
                times[k].append(build(tree, a.folder.resolve(), tmp / f"{k}.nc"))
            with xr.open_dataset(tmp / "before.nc") as x, xr.open_dataset(tmp / "after.nc") as y:
                xr.testing.assert_identical(x.load(), y.load())
            print(f"round {r + 1}: before {times['before'][-1]:.2f} s, after {times['after'][-1]:.2f} s "
                  f"(summaries identical)", flush=True)
        med = {k: statistics.median(v) for k, v in times.items()}
        for k, v in times.items():
            print(f"{k:6s} {a.__dict__[k]}: median {med[k]:.2f} s (min {min(v):.2f}, max {max(v):.2f}) over "
                  f"{len(v)} rounds")
        print(f"after/before: {med['after'] / med['before']:.3f} (before/after {med['before'] / med['after']:.2f}x)")
        for tree in trees.values():
            if tmp in tree.parents:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(tree)],
                               capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
