"""The rerun ensemble on the final engine, in the order of its budget (docs/reproduction.md, The budget of runs),
each campaign seeded with the records the others already hold of its members.

    python benchmarks/rerun_ensemble.py [--only NAME ...] [--dry-run] [--results DIR]

Campaigns and folders, in order: mixing-abs, paper (``results/paper-rerun``: ``results/paper`` keeps the records of
before the mixing length took |u|), paper-onset (``results/paper-onset-rerun``), sleeping (its study completed;
its "off" members are the paper scene's), restitution, cessation, ignition, ignition-disordered, domain-long,
armouring-bimodal, armouring. Before each campaign runs, every member of it that has a record in one of the
folders made on this engine (those above, never ``results/paper`` or ``results/paper-onset``) gets that record
copied into its folder: a record is named by the member's digest, a hash of its resolved scene, so the same
digest is the same run (bit for bit on this engine and machine kind, ``saltation campaign verify``). Then
``saltation campaign run NAME -o FOLDER`` runs what is missing; it resumes, so the script may be stopped and
started again at any time. Run it from a checkout that does not change while it runs (``git worktree add
--detach DIR COMMIT``, then ``PYTHONPATH=DIR/src python DIR/benchmarks/rerun_ensemble.py --results
/path/to/results``), so that every member is run by the same code.

It runs only on a machine of the kind that made the records already there (core/machine.py: numpy's SIMD
targets and the C library), so that every record of a campaign is what one machine kind computes and
``saltation campaign verify`` can check each bit for bit. On a machine whose numpy dispatches to AVX-512 kernels
the records of an AVX2 machine lack, it says which targets to switch off (``NPY_DISABLE_CPU_FEATURES``, set before
Python starts); ``--any-machine`` runs anyway.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import netCDF4

from saltation.campaign.records import has_record, record_path
from saltation.campaign.spec import load_campaign
from saltation.core.machine import machine_kind, same_kind, simd_to_disable

#: (campaign, folder under the results folder), in the budget's order
ORDER = (("mixing-abs", "mixing-abs"), ("paper", "paper-rerun"), ("paper-onset", "paper-onset-rerun"),
         ("sleeping", "sleeping"), ("restitution", "restitution"), ("cessation", "cessation"),
         ("ignition", "ignition"), ("ignition-disordered", "ignition-disordered"), ("domain-long", "domain-long"),
         ("armouring-bimodal", "armouring-bimodal"), ("armouring", "armouring"))


def seed_records(name: str, target: Path, sources: list[Path], dry_run: bool) -> int:
    """Copy into ``target`` the records of ``name``'s members that a folder of ``sources`` holds; returns how many."""
    copied = 0
    for m in load_campaign(name).members:
        if has_record(target, m.digest):
            continue
        for src in sources:
            if src != target and has_record(src, m.digest):
                if not dry_run:
                    record_path(target, m.digest).parent.mkdir(parents=True, exist_ok=True)
                    shutil.copy2(record_path(src, m.digest), record_path(target, m.digest))
                copied += 1
                break
    return copied


def records_machine(folders: list[Path]) -> tuple[Path, dict] | None:
    """The machine attributes of the newest record in ``folders`` that names its machine, and its path."""
    paths = sorted((path for folder in folders for path in (folder / "records").glob("*.nc")),
                   key=lambda path: path.stat().st_mtime, reverse=True)
    for path in paths:
        with netCDF4.Dataset(path, "r") as nc:
            if "machine_cpu" in nc.ncattrs():
                return path, {k: str(nc.getncattr(k)) for k in nc.ncattrs() if k.startswith("machine_")}
    return None


def refuse_other_machine(folders: list[Path]) -> str | None:
    """Why this machine must not add records to ``folders`` (None when it may): it is another kind than the one
    that made their newest record."""
    found = records_machine(folders)
    if found is None:
        return None
    path, there = found
    here = machine_kind()
    if same_kind(here, there) is not False:
        return None
    what = (f"{path} was made with numpy's SIMD targets {there.get('machine_simd')!r} and "
            f"{there.get('machine_libc')}; here they are {here['machine_simd']!r} and {here['machine_libc']}")
    off = simd_to_disable(here, there)
    if off:
        return f"{what}. Run it with NPY_DISABLE_CPU_FEATURES=\"{off}\" set, or with --any-machine"
    return f"{what}, and no setting here makes them agree: run it on such a machine, or with --any-machine"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", default=None, metavar="NAME", help="these campaigns only (in the order)")
    p.add_argument("--dry-run", action="store_true", help="say what would be copied and run; copy and run nothing")
    p.add_argument("--results", type=Path, default=Path("results"), help="the results folder (default results)")
    p.add_argument("--any-machine", action="store_true",
                   help="add records even where this machine is of another kind than the one that made the others")
    a = p.parse_args(argv)
    names = [n for n, _ in ORDER]
    for n in a.only or ():
        if n not in names:
            p.error(f"--only {n}: expected one of {', '.join(names)}")
    sources = [a.results / folder for _, folder in ORDER]
    why = None if a.any_machine or a.dry_run else refuse_other_machine(sources)
    if why:
        print(f"rerun_ensemble: not run: {why}", file=sys.stderr)
        return 2
    for name, folder in ORDER:
        if a.only and name not in a.only:
            continue
        target = a.results / folder
        members = load_campaign(name).members
        copied = seed_records(name, target, sources, a.dry_run)
        have = sum(has_record(target, m.digest) for m in members) + (copied if a.dry_run else 0)
        print(f"{name} -> {target}: {len(members)} members, {copied} records copied, {len(members) - have} to run",
              flush=True)
        if a.dry_run or have == len(members):
            continue
        cmd = [sys.executable, "-m", "saltation", "campaign", "run", name, "-o", str(target)]
        rc = subprocess.call(cmd, env=os.environ.copy())
        if rc != 0:
            print(f"{name}: saltation campaign run exited {rc}; stopping here", flush=True)
            return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
