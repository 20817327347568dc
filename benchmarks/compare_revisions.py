"""``saltation bench`` of two source trees, side by side in one run: before/after ratios.

    python benchmarks/compare_revisions.py --before REV [--after REV] [--rounds 3] [--steps 3000] [--repeats 5]
                                           [--threads 1 2] [--json FILE] [-- --set KEY=VALUE ...]

Measures the paper scene's step (or the scene ``saltation bench`` is given after ``--``), static, at each
thread count, in two revisions. Each tree runs in its own process (``PYTHONPATH=<tree>/src``, its own empty numba cache, warmed
once), the two alternating ``--rounds`` times so that a change in the machine's load hits both
alike; every round is one ``saltation bench`` (its own median over ``--repeats``). Reported: per
tree and thread count the median over the rounds of those medians [us/step], the spread (min-max)
and the ratio after/before.

    python benchmarks/compare_revisions.py --before 5cfd5b8 --after HEAD --rounds 3

(the command of the function-alignment figure of docs/performance.md; a bed file of the older revision,
``-- --set grains.file=BED``, keeps both on one bed when the bed key has changed between them). A revision is checked out into a temporary git worktree; a path to a source tree (a folder with
``src/saltation``) is used as it is.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def tree_of(spec: str, tmp: Path) -> Path:
    path = Path(spec)
    if (path / "src" / "saltation").is_dir():
        return path.resolve()
    target = tmp / f"tree-{len(list(tmp.iterdir()))}"
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(target), spec], check=True,
                   capture_output=True)
    return target


def bench(tree: Path, cache: Path, args) -> dict:
    out = cache / "result.json"
    env = dict(os.environ, PYTHONPATH=str(tree / "src"), SALTATION_CACHE=str(cache))
    cmd = [sys.executable, "-m", "saltation", "bench", "--steps", str(args.steps), "--repeats", str(args.repeats),
           "--threads", *map(str, args.threads), "--no-compile", "--json", str(out), *args.extra]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=3600, cwd=tmp_cwd(cache))
    if r.returncode != 0:
        raise RuntimeError(f"bench of {tree} failed:\n{r.stderr}")
    return json.loads(out.read_text())


def tmp_cwd(cache: Path) -> str:
    d = cache / "cwd"
    d.mkdir(exist_ok=True)
    return str(d)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--before", required=True, help="git revision or source tree")
    p.add_argument("--after", default=str(ROOT), help="git revision or source tree (default: this checkout)")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--steps", type=int, default=3000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--json", default=None, help="also write the results here")
    p.add_argument("extra", nargs="*", help="further arguments of saltation bench (after --), e.g. --set ...")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        (tmp / "trees").mkdir()
        trees = {"before": tree_of(args.before, tmp / "trees"), "after": tree_of(args.after, tmp / "trees")}
        caches = {k: tmp / f"cache-{k}" for k in trees}
        for c in caches.values():
            c.mkdir()
        results = {k: [] for k in trees}
        try:
            for k in trees:  # warm: compile and settle (or find) the bed once per tree, untimed
                bench(trees[k], caches[k], argparse.Namespace(**{**vars(args), "steps": 20, "repeats": 1}))
            for r in range(args.rounds):
                order = ("before", "after") if r % 2 == 0 else ("after", "before")
                for k in order:
                    results[k].append(bench(trees[k], caches[k], args))
                    sys.stderr.write(f"round {r + 1}/{args.rounds}: {k} done\n")
        finally:
            for k, t in trees.items():
                if str(t).startswith(str(tmp)):
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(t)],
                                   capture_output=True)
    machine = results["after"][0]["machine"]
    print(f"machine: {machine['cpu']}, {machine['cores']} cores; python {machine['python']}, "
          f"numpy {machine['numpy']}, numba {machine['numba']}")
    print(f"before = {args.before}, after = {args.after}; {args.rounds} alternating rounds of saltation bench "
          f"--steps {args.steps} --repeats {args.repeats} {' '.join(args.extra)}")
    print(f"{'threads':>7} {'before us/step':>16} {'after us/step':>15} {'after/before':>13}   (median of the rounds' "
          "medians; min-max)")
    summary = []
    for i, t in enumerate(args.threads):
        b = [res["results"][i]["us_per_step"] for res in results["before"]]
        a = [res["results"][i]["us_per_step"] for res in results["after"]]
        mb, ma = statistics.median(b), statistics.median(a)
        print(f"{t:>7} {mb:>8.1f} ({min(b):.1f}-{max(b):.1f}) {ma:>7.1f} ({min(a):.1f}-{max(a):.1f}) {ma / mb:>9.3f}")
        summary.append({"threads": t, "before_us_per_step": b, "after_us_per_step": a, "ratio": ma / mb})
    if args.json:
        Path(args.json).write_text(json.dumps({"machine": machine, "args": vars(args), "rows": summary}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
