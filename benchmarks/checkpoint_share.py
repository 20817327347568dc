"""The share of a campaign member's wall time spent writing checkpoints, read off kept records.

    python benchmarks/checkpoint_share.py results/cessation [results/cessation-low ...] [--since 2026-12-24T23:50]

Every record holds its run's ``wall_time_run`` and ``wall_time_checkpoints`` (the time ``CheckpointWriter`` spent
writing the state and the partial output; io/checkpoint.py). Printed per folder and machine (``machine_cpu``), and
split at ``--since`` (the time a member's run ended, from the folder's ``campaign.log``: the records made before
and after a change of the checkpoint policy), the median share over the members and its range, and the checkpoint
time per simulated second. Only members that ran whole in one process are counted (a resumed member's wall times
are those of its last part).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import netCDF4


def member_runs(folder: Path) -> dict[str, dict]:
    """The last ``run`` event of each digest in ``folder/campaign.log``."""
    out = {}
    log = folder / "campaign.log"
    if log.is_file():
        for line in log.read_text().splitlines():
            e = json.loads(line)
            if e.get("event") == "run":
                out[e["digest"]] = e
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("folders", nargs="+", type=Path)
    p.add_argument("--since", default=None, help="ISO time: split the members whose run ended before and after it")
    a = p.parse_args(argv)
    for folder in a.folders:
        runs = member_runs(folder)
        groups: dict[tuple, list[tuple[float, float]]] = {}
        for path in sorted((folder / "records").glob("*.nc")):
            digest = path.stem
            ev = runs.get(digest)
            if ev is None or ev.get("resumed_from_s") is not None:
                continue
            with netCDF4.Dataset(path) as nc:
                wall = float(nc["wall_time_run"][...])
                ckpt = float(nc["wall_time_checkpoints"][...])
                simulated = float(nc["simulated_time"][...])
                cpu = str(getattr(nc, "machine_cpu", "?"))
            part = "" if a.since is None else ("after" if ev["time"] >= a.since else "before")
            groups.setdefault((cpu, part), []).append((ckpt / wall, ckpt / simulated))
        for (cpu, part), rows in sorted(groups.items()):
            shares = [r[0] for r in rows]
            per_s = [r[1] for r in rows]
            print(f"{folder} {cpu} {part}: {len(rows)} members; checkpoints {statistics.median(shares):.1%} of the "
                  f"wall time (median; {min(shares):.1%}-{max(shares):.1%}), "
                  f"{statistics.median(per_s):.2f} s per simulated second")
    return 0


if __name__ == "__main__":
    sys.exit(main())
