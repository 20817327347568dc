"""The budget of the results issue's runs, in core-hours on this machine, estimated before they run.

Each planned campaign's members carry an estimated work in grain-steps (``campaign/spec.py: member_cost``: grains x
duration / dt, dt of the smallest grain the sample holds). The time per grain-step is calibrated on a campaign
that ran here (its log's wall time of every member run in one go, not resumed, over its estimated grain-steps):
the median over the members, and for the range the fastest and the slowest sample's median rate (a bed in
transport costs more per grain-step than a still one). Members shared with another campaign (the same digest) are counted
once, where they are first listed.

    python benchmarks/run_budget.py [--calibrate results/paper] [CAMPAIGN ...]
    python benchmarks/run_budget.py --spent results/cessation results/cessation-low ...

Prints, per campaign, its runs, grain-steps and core-hours (median rate, and the range of the rates per sample),
and the total. The figures are estimates for planning; the runs' own logs give what they cost: ``--spent`` sums,
per kept campaign folder, the wall time its log gives every run of a member and the settling of beds, and counts the failed tries (their
log lines give no wall time; a member resumed from a checkpoint counts from its resume only, so such a figure is a lower bound, and says how
many), and names the machine that finished each record (a resumed run may have begun on another).
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

from saltation.campaign import load_campaign

from common import machine_line

#: the results issue's runs, in its order of priority
PLAN = ["mixing-abs", "paper", "paper-onset", "restitution", "cessation", "ignition", "ignition-disordered",
        "domain-long"]


def calibrate(folder: Path) -> dict:
    """Seconds per grain-step of the members of a campaign folder that ran in one go: median, and per sample."""
    index = json.loads((folder / "campaign.json").read_text())
    name = index.get("name") or folder.name
    camp = load_campaign(name)
    # the folder's members by its own digests (an index written before a default changed keeps the old ones),
    # their cost from today's member with the same parameters
    by_params = {json.dumps(m.params, sort_keys=True): m.cost for m in camp.members}
    cost, sigma = {}, {}
    for m in index["members"]:
        key = json.dumps(m["params"], sort_keys=True)
        if key in by_params:
            cost[m["digest"]] = by_params[key]
            sigma[m["digest"]] = m["params"].get("sigma_phi")
    rates, per = [], {}
    for line in (folder / "campaign.log").read_text().splitlines():
        e = json.loads(line)
        if e.get("event") != "run" or e.get("resumed_from_s") or e.get("digest") not in cost:
            continue
        r = e["wall_s"] / cost[e["digest"]]
        rates.append(r)
        per.setdefault(sigma[e["digest"]], []).append(r)
    return {"median": statistics.median(rates), "runs": len(rates),
            "per_sample": {k: statistics.median(v) for k, v in sorted(per.items(), key=lambda kv: str(kv[0]))}}


def spent(folder: Path) -> dict:
    """What a kept campaign folder cost, from its log and records (see the module docstring)."""
    import netCDF4

    log = folder / "campaign.log"
    if not log.is_file():
        raise SystemExit(f"{log}: no campaign log (a folder written by saltation campaign run)")
    last, runs_s, failed_s, beds_s, failed = {}, 0.0, 0.0, 0.0, 0
    for line in log.read_text().splitlines():
        e = json.loads(line)
        event, wall = e.get("event"), e.get("wall_s")
        failed += event == "failed"  # a failed try's log line gives no wall time
        if wall is None:
            continue
        if event == "run":
            last[e["digest"]] = e
            runs_s += wall
        elif event == "failed":
            failed_s += wall
        elif event == "bed":
            beds_s += wall
    machines = {}
    for path in sorted((folder / "records").glob("*.nc")):
        with netCDF4.Dataset(path, "r") as nc:
            cpu = nc.getncattr("machine_cpu") if "machine_cpu" in nc.ncattrs() else "not named"
        machines[cpu] = machines.get(cpu, 0) + 1
    return {"runs": len(last), "resumed": sum(bool(e.get("resumed_from_s")) for e in last.values()),
            "failed": failed, "run_hours": runs_s / 3600, "other_hours": (failed_s + beds_s) / 3600,
            "core_hours": (runs_s + failed_s + beds_s) / 3600, "machines": machines}


def print_spent(folders) -> None:
    print("| folder | members run | of them resumed (counted from the resume) | failed tries | core-hours: runs "
          "| settling beds | records by the machine that finished them |")
    print("|---|---|---|---|---|---|---|")
    for folder in folders:
        r = spent(folder)
        where = ", ".join(f"{k} {v}" for k, v in sorted(r["machines"].items()))
        print(f"| {folder} | {r['runs']} | {r['resumed']} | {r['failed']} | {r['run_hours']:.1f} | "
              f"{r['other_hours']:.2f} | {where} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaigns", nargs="*", default=PLAN)
    ap.add_argument("--calibrate", default="results/paper", type=Path, help="a campaign folder that ran here (default results/paper: the rerun ensemble, in several sittings; its records name the machine)")
    ap.add_argument("--spent", nargs="+", type=Path, default=None, metavar="DIR",
                    help="kept campaign folders: what their runs cost, from their logs")
    args = ap.parse_args(argv)
    if args.spent:
        print_spent(args.spent)
        return 0
    cal = calibrate(args.calibrate)
    lo, hi = min(cal["per_sample"].values()), max(cal["per_sample"].values())
    print(machine_line())
    print(f"calibrated on {args.calibrate} ({cal['runs']} member runs): median {cal['median'] * 1e9:.0f} ns per "
          f"grain-step; per sample " + ", ".join(f"{k}: {v * 1e9:.0f}" for k, v in cal["per_sample"].items()))
    print()
    print("| campaign | runs | grain-steps | core-hours (median rate) | core-hours (range) |")
    print("|---|---|---|---|---|")
    seen, total, total_lo, total_hi = set(), 0.0, 0.0, 0.0
    for name in args.campaigns:
        camp = load_campaign(name)
        new = [m for m in camp.members if m.digest not in seen]
        seen.update(m.digest for m in camp.members)
        steps = sum(m.cost for m in new)
        h = steps * cal["median"] / 3600
        total += h
        total_lo += steps * lo / 3600
        total_hi += steps * hi / 3600
        shared = len(camp.members) - len(new)
        print(f"| {name} | {len(new)}" + (f" (+{shared} shared)" if shared else "") + f" | {steps:.3g} | {h:.1f} | "
              f"{steps * lo / 3600:.1f}-{steps * hi / 3600:.1f} |")
    print(f"| total | | | {total:.1f} | {total_lo:.1f}-{total_hi:.1f} |")
    print(f"\non two cores: about {total / 2:.0f} h of wall time")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
