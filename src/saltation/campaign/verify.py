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

Which check it makes depends on the machine (docs/reproduction.md, "Bit for bit, and where not"). A record
names the kind of machine that made it (``machine_simd``, numpy's SIMD targets, and ``machine_libc``, beside
``machine_cpu``: core/machine.py). On the same kind,
or for a record that names none (made before records named their machine), the check is *bitwise*, as above.
On another kind it is *statistical*: the member's cell (its parameters but the seed) is run again here for up
to ``seeds`` of its seeds with records, and the mean over seeds of each of :data:`STATISTICS` is compared with
the kept records' by Welch's t-test; the member agrees when no test rejects at :data:`ALPHA`. ``mode`` forces
one or the other. The report says which check it made.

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
from ..core.machine import machine_kind, same_kind, simd_to_disable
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


#: the summary statistics a statistical check compares (each at every window of the record)
STATISTICS = ("total_flux", "d50_transport")
#: the two-sided level of each Welch test of a statistical check
ALPHA = 0.01
MODES = ("auto", "bitwise", "statistical")


def _cell(campaign, folder, member) -> list:
    """The members of ``member``'s cell (the same parameters but the seed) that have a record, by seed."""
    def key(m):
        return {k: v for k, v in m.params.items() if k != "seed"}

    same = [m for m in campaign.members if key(m) == key(member) and has_record(folder, m.digest)]
    return sorted(same, key=lambda m: m.params.get("seed", 0))


def _seeds_of(campaign, folder, member, seeds: int) -> list:
    """``member`` and the lowest other seeds of its cell with records, ``seeds`` members in all (by seed)."""
    others = [m for m in _cell(campaign, folder, member) if m.digest != member.digest]
    chosen = [member] + others[: max(0, int(seeds) - 1)]
    return sorted(chosen, key=lambda m: m.params.get("seed", 0))


def _values(records, name) -> np.ndarray:
    """(seeds, windows) values of ``name`` over records (NaN where a record lacks it)."""
    rows = []
    for r in records:
        rows.append(np.atleast_1d(np.asarray(r[name].values, dtype=float)) if name in r else np.array([np.nan]))
    width = max(len(x) for x in rows)
    return np.array([np.pad(x, (0, width - len(x)), constant_values=np.nan) for x in rows])


def compare_statistics(new_records, old_records) -> list[dict]:
    """Welch's t-test of each of :data:`STATISTICS` at each window: the kept records against the new ones."""
    from scipy import stats

    out = []
    windows = [str(w) for w in old_records[0]["window"].values] if "window" in old_records[0].coords else [""]
    for name in STATISTICS:
        old, new = _values(old_records, name), _values(new_records, name)
        for k, window in enumerate(windows[: old.shape[1]]):
            a, b = old[:, k][np.isfinite(old[:, k])], new[:, k][np.isfinite(new[:, k])]
            if a.size == 0 or b.size == 0:
                continue
            se_a = float(np.std(a, ddof=1) / np.sqrt(a.size)) if a.size > 1 else np.nan
            se_b = float(np.std(b, ddof=1) / np.sqrt(b.size)) if b.size > 1 else np.nan
            if np.array_equal(np.sort(a), np.sort(b)):
                p = 1.0
            elif a.size > 1 and b.size > 1 and (se_a > 0 or se_b > 0):
                p = float(stats.ttest_ind(a, b, equal_var=False).pvalue)
            else:
                p = np.nan  # one seed each and different: no test
            out.append({"name": name, "window": window, "old": (float(a.mean()), se_a, int(a.size)),
                        "new": (float(b.mean()), se_b, int(b.size)), "p": p,
                        "agree": bool(np.isfinite(p) and p >= ALPHA)})
    return out


def verify(folder, members: list[str] | None = None, work=None, stream=None, mode: str = "auto",
           seeds: int = 3) -> list[dict]:
    """Run the chosen members of ``folder`` again into ``work`` (a temporary folder when None) and compare each
    record with the stored one: bit for bit on the machine kind that made it, statistically on another (``mode``
    auto; or as ``mode`` says). Returns one dict per member: label, digest, the two compiled steps, ``check``
    (bitwise or statistical), ``diffs`` (bitwise) or ``statistics`` (statistical) and ``error``."""
    if mode not in MODES:
        raise SceneError("--mode", mode, f"expected one of {', '.join(MODES)}")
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
        here = machine_kind()
        checks = {}
        to_run = {}
        for m in chosen:
            old = read_record(record_path(folder, m.digest))
            kind = same_kind(old.attrs, here)
            check = mode if mode != "auto" else ("statistical" if kind is False else "bitwise")
            checks[m.digest] = (check, kind, dict(old.attrs))
            runs = [m] if check == "bitwise" else _seeds_of(campaign, folder, m, seeds)
            to_run.update({r.digest: r for r in runs})
        sub = dataclasses.replace(campaign, members=list(to_run.values()))
        run_folder = work / "runs-of-verify"
        report = run_campaign(sub, run_folder, workers=1, stream=stream, summary=False)
        failed = {m.digest: err for m, err in report["failed"]}
        results = []
        for m in chosen:
            old = read_record(record_path(folder, m.digest))
            check, kind, stored = checks[m.digest]
            entry = {"label": m.label, "digest": m.digest, "stored_step": old.attrs.get("compiled_step"),
                     "new_step": None, "diffs": None, "statistics": None, "error": failed.get(m.digest),
                     "compared": len(compared_variables(old)), "check": check, "same_kind": kind,
                     "stored_machine": stored.get("machine_cpu"), "this_machine": here["machine_cpu"],
                     "stored_simd": stored.get("machine_simd"), "this_simd": here.get("machine_simd"),
                     "disable": simd_to_disable(here, stored) if kind is False else None}
            if check == "statistical":
                cell = _seeds_of(campaign, folder, m, seeds)
                errors = [failed[c.digest] for c in cell if c.digest in failed]
                entry["error"] = errors[0] if errors else None
                entry["seeds"] = [c.params.get("seed") for c in cell]
            if entry["error"] is None:
                new = read_record(record_path(run_folder, m.digest))
                entry["new_step"] = new.attrs.get("compiled_step")
                if check == "bitwise":
                    entry["diffs"] = compare_records(new, old)
                else:
                    olds = [read_record(record_path(folder, c.digest)) for c in cell]
                    news = [read_record(record_path(run_folder, c.digest)) for c in cell]
                    entry["statistics"] = compare_statistics(news, olds)
            results.append(entry)
        return results
    finally:
        if scratch is not None:
            scratch.cleanup()


def _which(r) -> str:
    cpus = (f"{r['stored_machine']}; here {r['this_machine']}" if r['stored_machine'] != r['this_machine']
            else r['this_machine'])
    simd = (f"numpy {r['stored_simd']}; here {r['this_simd']}" if r.get('stored_simd') != r.get('this_simd')
            else f"numpy {r.get('this_simd')}")
    where = {True: f"the machine kind that made it ({simd}; CPU {cpus})",
             None: "a record that names no machine kind",
             False: f"another machine kind ({simd}; CPU {cpus})"}[r.get("same_kind")]
    if r.get("check") == "statistical":
        return (f"checked statistically, seeds {', '.join(str(s) for s in r.get('seeds', []))} of its cell run "
                f"again, on {where}")
    return f"checked bit for bit, on {where}"


def _hint(r) -> str:
    """How to make this machine compute as the record's did, where switching numpy's SIMD targets off does it."""
    if not r.get("disable"):
        return ""
    return (f"  (numpy dispatches here to {r['disable']}, which the record's machine did not. This engine's grain "
            f"volumes do not depend on it (kernels/state.py: sphere_volume), so --mode bitwise checks across the "
            f"two; a record of an engine before that reproduces bit for bit only with "
            f"NPY_DISABLE_CPU_FEATURES=\"{r['disable']}\"; docs/reproduction.md)\n")


def agrees(r) -> bool:
    """A verified member passes: it ran, and is identical (bitwise) or agrees in every test (statistical)."""
    if r["error"] is not None:
        return False
    if r.get("check") == "statistical":
        return bool(r["statistics"]) and all(t["agree"] for t in r["statistics"])
    return not r["diffs"]


def verify_report(results: list[dict]) -> str:
    """One line per member: which check it made, then identical / agree, or what differs."""
    out = io.StringIO()
    for r in results:
        head = (f"{r['label']} ({r['digest']}): stored step {r['stored_step']}, this engine {r['new_step']}; "
                f"{_which(r)}: ")
        if r["error"] is not None:
            out.write(head + f"FAILED to run: {r['error']}\n")
        elif r.get("check") == "statistical":
            parts = []
            for t in r["statistics"]:
                (mo, so, no), (mn, sn, nn) = t["old"], t["new"]
                parts.append(f"{t['name']} {t['window']}: kept {mo:.4g} +- {so:.2g} ({no}), here {mn:.4g} +- {sn:.2g} "
                             f"({nn}), Welch p = {t['p']:.2g}")
            verdict = "AGREE" if agrees(r) else f"DISAGREE (a test rejects at {ALPHA:g}, or none could be made)"
            out.write(head + f"{verdict}: " + "; ".join(parts) + "\n")
        elif not r["diffs"]:
            out.write(head + f"identical ({r['compared']} coordinates and variables of the record, bit for bit; "
                             "wall times not compared)\n")
        else:
            shown = ", ".join(f"{name} (largest difference {d:.3g})" for name, d in r["diffs"][:8])
            more = f" and {len(r['diffs']) - 8} more" if len(r["diffs"]) > 8 else ""
            out.write(head + f"DIFFERENT: {shown}{more}\n")
        out.write(_hint(r))
    return out.getvalue().rstrip("\n")
