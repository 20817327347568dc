"""``saltation campaign ...``: run, inspect, summarise and plot a parameter study.

    saltation campaign run CAMPAIGN -o DIR [--dask ADDRESS | --dask local] [--workers N]
    saltation campaign show CAMPAIGN
    saltation campaign status DIR
    saltation campaign summary DIR
    saltation campaign records DIR
    saltation campaign figures DIR [DIR ...] -o FIGDIR [--format png pdf]
    saltation campaign findings DIR [DIR ...]
    saltation campaign tables DIR [DIR ...]
    saltation campaign flux-level DIR [DIR ...] [--grain-density KG_M3]
    saltation campaign d50-profile DIR [DIR ...] [--figure PATH] [--top CM]
    saltation campaign sensitivity DIR [--reference VARIANT]

CAMPAIGN is a campaign TOML file or the name of a shipped one (``paper``). Several DIRs
(e.g. ``runs/paper runs/paper-onset``) are summaries of one study with other seeds, combined
along ``seed``.
"""

from __future__ import annotations

import sys


def _terminate(signum, frame):
    sys.stderr.write("saltation: campaign stopped; its running members keep their checkpoints: run the same "
                     "command again to resume\n")
    raise SystemExit(128 + signum)  # unwinds through run_campaign, which stops the running members


def cmd_run(args):
    import signal

    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _run(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args):
    from .runner import run_campaign
    from .spec import load_campaign

    campaign = load_campaign(args.campaign)
    report = run_campaign(campaign, args.output, dask=args.dask, workers=args.workers)
    failed = report["failed"]
    print(f"{args.output}: {len(report['done'])} run, {len(report['skipped'])} already complete, "
          f"{len(failed)} failed, of {len(campaign.members)} members")
    for m, err in failed:
        sys.stderr.write(f"saltation: member {m.label} failed: {err}\n")
    return 1 if failed else 0


def cmd_show(args):
    from .spec import load_campaign

    c = load_campaign(args.campaign)
    print(f"campaign {c.name}: {len(c.members)} members over "
          + " x ".join(f"{d.name} ({d.key}, {len(d.values)})" for d in c.dims)
          + f"; base scene {c.base or 'paper (embedded)'}")
    for d in c.dims:
        print(f"  {d.name}: " + ", ".join(str(v) for v in d.values))
    if c.seeds is not None and len(c.seeds) == 1:
        print(f"  seed: {c.seeds[0]} (fixed)")
    samples = len({m.sample for m in c.members})
    print(f"  {samples} bed sample{'' if samples == 1 else 's'}")
    for m in c.members:
        print(f"  {m.label:<48} {m.file}  bed {m.sample or '(grains.file)'}")
    return 0


def cmd_status(args):
    from .runner import status, wall_times

    rows = status(args.dir)
    for r in rows:
        label = " ".join(f"{k}={v}" for k, v in r["params"].items())
        print(f"  {label:<40} {r['state']:<20} {r['file']}" + (f"  {r['error']}" if r["error"] else ""))
    done = sum(r["state"] == "done" for r in rows)
    failed = sum(r["state"] == "failed" for r in rows)
    print(f"{args.dir}: {done}/{len(rows)} done, {len(rows) - done} left" + (f" ({failed} failed)" if failed else ""))
    t = wall_times(args.dir)
    if t["members"]:
        print(f"{args.dir}: {t['members']} member runs logged, {t['member_s'] / 3600:.2f} h of member wall time"
              + (f"; {t['invocations']} campaign run(s) logged with start and end, {t['wall_s'] / 3600:.2f} h"
                 if t["invocations"] else ""))
    return 0


def cmd_summary(args):
    from .summary import write_summary

    path = write_summary(args.dir)
    print(path)
    return 0


def cmd_records(args):
    from .summary import write_records

    paths = write_records(args.dir)
    for p in paths:
        print(p)
    print(f"{args.dir}: {len(paths)} record(s) written", file=sys.stderr)
    return 0


def cmd_figures(args):
    from .figures import make_figures

    paths = make_figures(args.dir, args.output, formats=args.format)
    for p in paths:
        print(p)
    return 0


def cmd_findings(args):
    from .findings import findings_table

    print(findings_table(args.dir))
    return 0


def cmd_tables(args):
    from .ensemble import ensemble_tables
    from .sources import open_summaries

    print(ensemble_tables(open_summaries(args.dir)))
    return 0


def cmd_flux_level(args):
    from .flux_level import flux_level_table

    print(flux_level_table(args.dir, rho_p_ref=args.grain_density))
    return 0


def cmd_d50_profile(args):
    from .height_profiles import minimum_table, profile_figure

    top = args.top * 1e-2
    print(minimum_table(args.dir, top=top))
    if args.figure:
        print(profile_figure(args.dir, args.figure, top=top))
    return 0


def cmd_verify(args):
    from .verify import verify, verify_report

    results = verify(args.dir, args.member, args.work)
    print(verify_report(results))
    return 0 if all(r["error"] is None and not r["diffs"] for r in results) else 1


def run_campaign_command(argv: list[str]) -> int:
    """Run ``saltation campaign ARGV...`` in this process; its exit status (2 for an error it reports)."""
    import argparse

    from ..core.errors import SaltationError

    parser = argparse.ArgumentParser(prog="saltation")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["campaign", *argv])
    try:
        return args.func(args)
    except SaltationError as exc:
        sys.stderr.write(f"saltation: error: {exc}\n")
        return 2


def cmd_doc_blocks(args):
    from .docblocks import blocks, update_page

    changed = update_page(args.page, run_campaign_command, check=args.check)
    n = len(blocks(open(args.page).read()))
    if args.check:
        for cmd in changed:
            print(f"{args.page}: the block of 'saltation campaign {cmd}' differs from what the command prints now")
        print(f"{args.page}: {n - len(changed)} of {n} blocks as their commands print them")
        return 1 if changed else 0
    print(f"{args.page}: {len(changed)} of {n} blocks rewritten")
    return 0


def cmd_sensitivity(args):
    from .sources import open_summaries
    from .sensitivity import sensitivity_table

    print(sensitivity_table(open_summaries(args.dir), args.reference))
    return 0


def add_parser(sub):
    """Add ``campaign`` and its subcommands to the ``saltation`` parser's subparsers ``sub``."""
    p = sub.add_parser("campaign", help="run a parameter study (e.g. the paper's 126 runs), summarise it, plot it",
                       description=__doc__.split("\n\n")[0])
    cs = p.add_subparsers(dest="campaign_command", required=True)
    r = cs.add_parser("run", help="run every member that is not complete (resuming interrupted ones), "
                                  "then write DIR/summary.nc")
    r.add_argument("campaign", help="campaign TOML file, or a shipped campaign: paper")
    r.add_argument("-o", "--output", required=True, metavar="DIR", help="campaign folder")
    r.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="run on the Dask cluster at ADDRESS (\"local\": a new LocalCluster)")
    r.add_argument("--workers", type=int, default=None, metavar="N",
                   help="processes (local pool or LocalCluster; default: all cores)")
    r.set_defaults(func=cmd_run)
    s = cs.add_parser("show", help="list a campaign's members, their output files and bed samples")
    s.add_argument("campaign")
    s.set_defaults(func=cmd_show)
    s = cs.add_parser("status", help="done / left of a campaign folder")
    s.add_argument("dir")
    s.set_defaults(func=cmd_status)
    s = cs.add_parser("summary", help="(re)build DIR/summary.nc from the complete member outputs")
    s.add_argument("dir")
    s.set_defaults(func=cmd_summary)
    s = cs.add_parser("records", help="write DIR/records/<digest>.nc for every complete member that has none (the "
                                      "small reduction that stands for the member: docs/campaigns.md)")
    s.add_argument("dir")
    s.set_defaults(func=cmd_records)
    several = "campaign folder or summary.nc; several: summaries of one study with other seeds, combined along seed"
    s = cs.add_parser("figures", help="Figures 1-8 of the paper from DIR/summary.nc (PNG and PDF)")
    s.add_argument("dir", nargs="+", help=several)
    s.add_argument("-o", "--output", required=True, metavar="FIGDIR", help="folder for the figures")
    s.add_argument("--format", nargs="+", default=["png", "pdf"], choices=["png", "pdf", "svg"])
    s.set_defaults(func=cmd_figures)
    s = cs.add_parser("findings", help="the paper's findings measured on DIR/summary.nc, as a Markdown table")
    s.add_argument("dir", nargs="+", help=several)
    s.set_defaults(func=cmd_findings)
    s = cs.add_parser("tables", help="onset fractions, steady flux and d50,t per (sigma_phi, Theta), mean +- 1 SE "
                                     "over the seeds, as Markdown tables")
    s.add_argument("dir", nargs="+", help=several)
    s.set_defaults(func=cmd_tables)
    s = cs.add_parser("flux-level", help="the steady Q* per Theta of the runs that transport against the wind-tunnel "
                                         "data of Creyssels et al. (2009), mean +- 1 SE, and straight-line fits")
    s.add_argument("dir", nargs="+", help=several)
    s.add_argument("--grain-density", type=float, default=2650.0, metavar="KG_M3",
                   help="grain density assumed for the data's scaling (not in the data; default 2650)")
    s.set_defaults(func=cmd_flux_level)
    s = cs.add_parser("d50-profile", help="steady d50,t(z) and q(z) per cell, binned above the bed, mean +- 1 SE over "
                                          "the seeds, and the test for a minimum of d50,t(z) up to 5 cm")
    s.add_argument("dir", nargs="+", help=several)
    s.add_argument("--figure", default=None, metavar="PATH", help="also draw the profiles (PNG or PDF)")
    s.add_argument("--top", type=float, default=5.0, metavar="CM", help="top of the height range [cm] (default 5)")
    s.set_defaults(func=cmd_d50_profile)
    s = cs.add_parser("sensitivity", help="a campaign with [variants]: each variant against the reference (the "
                                          "first), per cell, in units of the seed noise, as a Markdown table")
    s.add_argument("dir", nargs="+", help=several)
    s.add_argument("--reference", default=None, metavar="VARIANT", help="the variant compared with (default: the "
                                                                       "first)")
    s.set_defaults(func=cmd_sensitivity)
    s = cs.add_parser("verify", help="run members of DIR again with this engine and compare their records with the "
                                     "stored ones, bit for bit (exit 1 when any differs)")
    s.add_argument("dir", help="campaign folder with records (e.g. results/paper)")
    s.add_argument("--member", action="append", default=None, metavar="NAME=VALUE,...",
                   help="a member by its parameters, e.g. sigma_phi=0.3,shields=0.01,seed=1 (repeatable; default: "
                        "the cheapest member with a record)")
    s.add_argument("--work", default=None, metavar="W", help="scratch folder for the runs (default: a temporary one)")
    s.set_defaults(func=cmd_verify)
    s = cs.add_parser("doc-blocks", help="rewrite (or --check) the blocks of a Markdown page that are the output of "
                                         "a campaign command (<!-- saltation campaign CMD --> ... <!-- end -->)")
    s.add_argument("page", help="Markdown file, e.g. docs/reproduction.md")
    s.add_argument("--check", action="store_true", help="change nothing; exit 1 when a block differs")
    s.set_defaults(func=cmd_doc_blocks)
    return p
