"""Run members of a campaign folder again with this engine and compare their records with the stored ones.

``saltation campaign verify DIR [--member NAME=VALUE,... ...] [--work W]`` reads the campaign from
``DIR/campaign.json`` (its text, with the seeds the index holds), runs the chosen members (by default the
cheapest member that has a record) into a scratch campaign folder ``W`` exactly as ``saltation campaign
run`` would, and compares the record each run leaves (campaign/records.py) with
``DIR/records/<digest>.nc``, variable by variable, bit for bit (NaN equal to NaN; the wall times, which
time the run, are not compared). The records name the compiled step that made them (attribute
``compiled_step``), so an engine whose step has another key (a faster one, say) shows here whether it
still computes the numbers of the ensemble: ``identical`` for each
member, or the variables that differ with their largest difference.

Example (the slow part is the run itself; the cheapest paper member takes about a minute on one core)::

    saltation campaign verify results/paper --work /tmp/verify
"""

from __future__ import annotations

import dataclasses
import io
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..core.errors import SceneError
from .records import has_record, read_record, record_path
from .spec import load_campaign, matches, parse_params, read_index


def select_members(campaign, folder, wanted: list[str] | None) -> list:
    """The members to verify: those matching each ``name=value,...`` of ``wanted`` (each must match exactly one
    member with a record), or the cheapest member with a record."""
    folder = Path(folder)
    stored = [m for m in campaign.members if has_record(folder, m.digest)]
    if not stored:
        raise SceneError("DIR", str(folder), "expected a campaign folder with member records (records/*.nc)")
    if not wanted:
        return [min(stored, key=lambda m: (np.nan_to_num(m.cost, nan=np.inf), m.digest))]
    out = []
    for text in wanted:
        want = parse_params(text, "--member")
        hits = [m for m in stored if matches(m, want)]
        if len(hits) != 1:
            names = ", ".join(sorted(stored[0].params))
            raise SceneError("--member", text, f"expected exactly one member with a record to match (dimensions: "
                                               f"{names}); {len(hits)} do")
        out.append(hits[0])
    return out


#: variables of a record that time the run rather than compute it (never the same twice): not compared
TIMINGS = ("wall_time",)


def compared_variables(rec) -> list[str]:
    """The coordinates and variables of a record that :func:`compare_records` compares (all but the timings)."""
    return [name for name in list(rec.coords) + list(rec.data_vars) if not str(name).startswith(TIMINGS)]


def compare_records(new, old) -> list[tuple[str, float]]:
    """The variables (and coordinates) of record ``old`` that ``new`` lacks or holds differently, each with its
    largest absolute difference (inf for a missing one or a changed shape); the wall times are not compared."""
    diffs = []
    for name in compared_variables(old):
        if name not in new.variables:
            diffs.append((name, np.inf))
            continue
        a, b = np.asarray(new[name].values), np.asarray(old[name].values)
        if a.shape != b.shape:
            diffs.append((name, np.inf))
            continue
        if a.dtype.kind in "fc":
            same = np.array_equal(a, b, equal_nan=True)
        else:
            same = np.array_equal(a, b)
        if not same:
            try:
                d = float(np.nanmax(np.abs(a.astype(float) - b.astype(float)))) if a.size else np.inf
            except (TypeError, ValueError):
                d = np.inf
            diffs.append((name, d))
    return diffs


def verify(folder, members: list[str] | None = None, work=None, stream=None) -> list[dict]:
    """Run the chosen members of ``folder`` again into ``work`` (a temporary folder when None) and compare each
    record with the stored one. Returns one dict per member: label, digest, the two compiled steps, ``diffs``."""
    from .runner import run_campaign

    folder = Path(folder).resolve()
    index = read_index(folder)
    stream = sys.stderr if stream is None else stream
    scratch = tempfile.TemporaryDirectory(prefix="saltation-verify-") if work is None else None
    work = Path(scratch.name if scratch else work).resolve()
    try:
        work.mkdir(parents=True, exist_ok=True)
        spec = work / "campaign.toml"
        spec.write_text(index["campaign_toml"])
        campaign = load_campaign(spec, seeds=index.get("seeds"))  # the seeds of the index (run with --seeds)
        chosen = select_members(campaign, folder, members)
        sub = dataclasses.replace(campaign, members=chosen)
        run_folder = work / "runs-of-verify"
        report = run_campaign(sub, run_folder, workers=1, stream=stream, summary=False)
        failed = {m.digest: err for m, err in report["failed"]}
        results = []
        for m in chosen:
            old = read_record(record_path(folder, m.digest))
            entry = {"label": m.label, "digest": m.digest, "stored_step": old.attrs.get("compiled_step"),
                     "new_step": None, "diffs": None, "error": failed.get(m.digest),
                     "compared": len(compared_variables(old))}
            if entry["error"] is None:
                new = read_record(record_path(run_folder, m.digest))
                entry["new_step"] = new.attrs.get("compiled_step")
                entry["diffs"] = compare_records(new, old)
            results.append(entry)
        return results
    finally:
        if scratch is not None:
            scratch.cleanup()


def verify_report(results: list[dict]) -> str:
    """One line per member: identical, or the variables that differ."""
    out = io.StringIO()
    for r in results:
        head = f"{r['label']} ({r['digest']}): stored step {r['stored_step']}, this engine {r['new_step']}: "
        if r["error"] is not None:
            out.write(head + f"FAILED to run: {r['error']}\n")
        elif not r["diffs"]:
            out.write(head + f"identical ({r['compared']} coordinates and variables of the record, bit for bit; "
                             "wall times not compared)\n")
        else:
            shown = ", ".join(f"{name} (largest difference {d:.3g})" for name, d in r["diffs"][:8])
            more = f" and {len(r['diffs']) - 8} more" if len(r["diffs"]) > 8 else ""
            out.write(head + f"DIFFERENT: {shown}{more}\n")
    return out.getvalue().rstrip("\n")
