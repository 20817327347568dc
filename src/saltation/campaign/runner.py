"""Run a campaign into a folder: skip what is done, prepare each bed sample once, run the rest, summarise.

The folder ``DIR``::

    campaign.json          the index: dimensions, members (parameters, digest, file), the campaign text
    campaign.log           one JSON line per event (bed prepared, member run / skipped / failed)
    beds/<sample>.nc       the settled bed of each sample, shared by the members of that sample
    runs/<digest>.nc       the output of each member (docs/output.md); complete = 1 when finished
    runs/<digest>.nc.checkpoints/   the run folder of a member that is running or was interrupted
    summary.nc             every member's results along the campaign's dimensions (summary.py)

A member whose output has ``complete = 1`` is skipped; any other member is run,
resuming from its checkpoints when its run folder holds one.
"""

from __future__ import annotations

import datetime
import json
import math
import sys
import time
from pathlib import Path

from ..io.bedfile import read_bed
from ..io.runfile import output_complete, output_progress
from .records import has_record, member_complete
from . import tasks
from .executors import make_executor
from .spec import Campaign, read_index, write_index
from .summary import write_summary


class Log:
    """``campaign.log``: one JSON object per line, appended by the campaign process only."""

    def __init__(self, folder):
        self.path = Path(folder) / "campaign.log"

    def write(self, event: str, **fields):
        rec = {"time": datetime.datetime.now().isoformat(timespec="seconds"), "event": event, **fields}
        with open(self.path, "a") as fh:
            fh.write(json.dumps(rec, default=str) + "\n")

    def read(self) -> list[dict]:
        if not self.path.is_file():
            return []
        out = []
        for line in self.path.read_text().splitlines():
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                continue
        return out


def _hms(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}"


class Progress:
    """Members done / running / left and an ETA from the finished members' wall times, on stderr."""

    def __init__(self, name: str, total: int, done: int, slots: int, stream=None):
        self.name, self.total, self.done, self.slots = name, total, done, max(1, slots)
        self.failed = 0
        self.walls: list[float] = []
        self.stream = sys.stderr if stream is None else stream

    def eta(self, in_flight: int) -> float:
        if not self.walls:
            return math.nan
        mean = sum(self.walls) / len(self.walls)
        return mean * math.ceil(in_flight / self.slots)

    def line(self, in_flight: int, note: str = ""):
        running = min(self.slots, in_flight)
        left = self.total - self.done - self.failed - running
        text = (f"campaign {self.name}: {self.done}/{self.total} done, {running} running, {left} left"
                + (f", {self.failed} failed" if self.failed else "") + f"; ETA {_hms(self.eta(in_flight))}"
                + (f"  [{note}]" if note else ""))
        self.stream.write(text + "\n")
        self.stream.flush()


def run_campaign(campaign: Campaign, folder, executor=None, dask: str | None = None, workers: int | None = None,
                 stream=None, summary: bool = True, members=None) -> dict:
    """Run every member of ``campaign`` (or of ``members``, some of them) that is not complete in ``folder``;
    returns a report.

    Without ``executor``, one is made when there is work, by
    :func:`executors.make_executor` from ``dask`` (an address or ``"local"``),
    ``workers`` and the campaign's ``[executor]`` section, and closed at the
    end; an ``executor`` given is used and left open. The
    report holds ``done`` (members run now), ``skipped`` (complete before),
    ``failed`` (``[(member, error)]``) and ``beds`` (samples prepared now).
    The folder's index is the whole campaign's (:func:`.spec.for_folder` makes
    the campaign and the members of a folder that holds other seeds of it), and
    so is the summary written at the end, with the hooks of the campaign's study
    (campaign/study.py).
    """

    folder = Path(folder).resolve()
    (folder / "runs").mkdir(parents=True, exist_ok=True)
    (folder / "beds").mkdir(parents=True, exist_ok=True)
    write_index(folder, campaign)
    log = Log(folder)
    stream = sys.stderr if stream is None else stream

    members = campaign.members if members is None else list(members)
    todo, skipped = [], []
    for m in members:
        (skipped if member_complete(folder, m) else todo).append(m)
    for m in skipped:
        log.write("skipped", digest=m.digest, params=m.params, reason="complete")
        if not has_record(folder, m.digest):  # complete on disk, stopped before its record: it gets it now
            _keep_record(folder, m, log, stream)
    report = {"done": [], "skipped": skipped, "failed": [], "beds": []}
    own = executor is None
    if todo:
        executor = executor or make_executor(dask, workers, campaign.executor)
        log.write("start", to_run=len(todo), complete=len(skipped), slots=executor.slots)
    t0 = time.perf_counter()
    try:
        if todo:
            stream.write(f"campaign {campaign.name}: {len(todo)} of {len(members)} members to run "
                         f"({len(skipped)} complete) on {executor.describe()}\n")
            _run(campaign, folder, todo, executor, log, report, Progress(campaign.name, len(members),
                                                                         len(skipped), executor.slots, stream))
        else:
            stream.write(f"campaign {campaign.name}: all {len(members)} members complete\n")
    except BaseException:  # an interrupt: drop what has not started (started members keep their checkpoints)
        if own and executor is not None:
            executor.close(cancel=True)
            executor = None
        raise
    finally:
        if own and executor is not None:
            executor.close()
        if todo:  # also after an interrupt: the span of this invocation, for the campaign's wall time
            log.write("end", done=len(report["done"]), failed=len(report["failed"]),
                      wall_s=time.perf_counter() - t0)
    if summary:

        if any(member_complete(folder, m) for m in campaign.members):
            path = write_summary(folder)
            stream.write(f"campaign {campaign.name}: summary {path}\n")
    return report


def _run(campaign, folder, todo, executor, log, report, progress):

    # 1. each bed sample once, before the members that share it; the longest members first (the pool takes
    # tasks in the order given), so that no long member starts last while the other cores idle
    todo = sorted(todo, key=_cost, reverse=True)
    by_sample: dict[str, list] = {}
    for m in todo:
        by_sample.setdefault(m.sample, []).append(m)
    bed_of = {s: folder / "beds" / f"{s}.nc" for s in by_sample if s is not None}
    runs = {}

    def submit_members(members):
        for m in members:
            task = {"scene": m.scene.to_toml(), "output": str(folder / m.file), "digest": m.digest,
                    "bed": str(bed_of[m.sample]) if m.sample is not None else None}
            runs[executor.submit(tasks.run_member, task, key=f"saltation-member-{m.digest}")] = m

    beds = {}
    for s, members in by_sample.items():
        if s is None or _bed_ready(bed_of[s]):
            submit_members(members)
        else:
            task = {"scene": members[0].scene.to_toml(), "bed": str(bed_of[s]), "sample": s}
            beds[executor.submit(tasks.prepare_sample, task, key=f"saltation-bed-{s}")] = s
    if beds:
        progress.stream.write(f"campaign {campaign.name}: preparing {len(beds)} bed sample(s)\n")
    # 2. beds and members in one loop, each as it finishes: a member's record is written as soon as the member
    # ends, also while the beds of other samples are still being settled (a campaign stopped then keeps it)
    while beds or runs:
        fut = _first_finished(executor, list(beds) + list(runs))
        if fut in beds:
            _bed_finished(campaign, beds.pop(fut), fut, by_sample, submit_members, log, report, progress)
        else:
            _member_finished(campaign, folder, runs.pop(fut), fut, runs, log, report, progress)


def _first_finished(executor, futures):
    """The first of ``futures`` to finish (or one already finished), through the executor's ``as_completed``."""
    it = executor.as_completed(futures)
    fut = next(iter(it))
    close = getattr(it, "close", None)
    if close is not None:
        close()
    return fut


def _bed_finished(campaign, s, fut, by_sample, submit_members, log, report, progress):
    res = fut.result()
    if res["ok"]:
        log.write("bed", sample=s, wall_s=res["wall_s"], where=res["where"])
        report["beds"].append(s)
        submit_members(by_sample[s])
    else:
        for m in by_sample[s]:
            _failed(campaign, m, f"bed sample {s}: {res['error']}", log, report, progress)


def _member_finished(campaign, folder, m, fut, runs, log, report, progress):
    try:
        res = fut.result()
    except Exception as exc:  # the executor lost the task (a worker died)
        res = {"ok": False, "error": f"{type(exc).__name__}: {exc}", "wall_s": math.nan}
    if res["ok"]:
        progress.done += 1
        progress.walls.append(res["wall_s"])
        log.write("run", digest=m.digest, params=m.params, wall_s=res["wall_s"], steps=res["steps"],
                  resumed_from_s=res["resumed_from_s"], where=res["where"])
        report["done"].append(m)
        _keep_record(folder, m, log, progress.stream)
        note = f"{m.label}: {res['wall_s']:.1f} s" + (
            f", resumed from t = {res['resumed_from_s']:.4g} s" if res["resumed_from_s"] is not None else "")
        progress.line(len(runs), note)
    else:
        _failed(campaign, m, res["error"], log, report, progress, traceback=res.get("traceback"))
        progress.line(len(runs))


def _failed(campaign, m, error, log, report, progress, **fields):
    """Log (with ``fields``), report and count the failure of member ``m`` (of its bed or its run), and say so on the
    progress stream."""
    progress.failed += 1
    log.write("failed", digest=m.digest, params=m.params, error=error, **fields)
    report["failed"].append((m, error))
    progress.stream.write(f"campaign {campaign.name}: FAILED {m.label}: {error}\n")


def _keep_record(folder, m, log, stream):
    """The record of a member that has just finished (campaign/records.py): what the campaign keeps of it if its
    output is lost. A record that cannot be written is reported and does not stop the campaign (the summary at the
    end writes it again)."""
    from .summary import write_member_record

    entry = {"file": m.file, "digest": m.digest, "coords": m.coords}
    try:
        write_member_record(folder, entry)
    except Exception as exc:  # a full disk, say: the output itself is complete
        log.write("record_failed", digest=m.digest, error=f"{type(exc).__name__}: {exc}")
        stream.write(f"campaign: no record for {m.label}: {type(exc).__name__}: {exc}\n")


def _cost(member) -> float:
    """The member's estimated grain-steps (spec.member_cost); 0 when unknown."""
    c = getattr(member, "cost", math.nan)
    return c if math.isfinite(c) else 0.0


def _bed_ready(path: Path) -> bool:
    if not path.is_file():
        return False
    try:

        read_bed(path)
        return True
    except Exception:
        return False


def wall_times(folder) -> dict:
    """The campaign's time from its log: ``invocations`` (spans of ``saltation campaign run`` that had work, from its
    start and end events), ``wall_s`` (their sum), ``members`` and ``member_s`` (the members run and the sum of their
    wall times: the core time on one slot each)."""
    spans, members, member_s = [], 0, 0.0
    for rec in Log(folder).read():
        if rec.get("event") == "end" and "wall_s" in rec:
            spans.append(float(rec["wall_s"]))
        elif rec.get("event") == "run" and rec.get("wall_s") is not None:
            members += 1
            member_s += float(rec["wall_s"])
    return {"invocations": len(spans), "wall_s": sum(spans), "members": members, "member_s": member_s}


def status(folder) -> list[dict]:
    """The state of every member in a campaign folder: ``done``, ``partial``, ``failed`` or ``to do``."""

    folder = Path(folder)
    index = read_index(folder)
    last = {}
    for rec in Log(folder).read():
        if "digest" in rec:
            last[rec["digest"]] = rec
    out = []
    for m in index["members"]:
        path = folder / m["file"]
        ckpt = path.with_name(path.name + ".checkpoints")
        if output_complete(path):
            state = "done"
        elif has_record(folder, m["digest"]):
            state = "done"  # its record: the output itself is not in this folder (campaign/records.py)
        elif last.get(m["digest"], {}).get("event") == "failed":
            state = "failed"
        elif path.is_file() or ckpt.is_dir():
            t = output_progress(path) if path.is_file() else None
            state = "partial" + (f" (t = {t:.4g} s)" if t is not None else "")
        else:
            state = "to do"
        out.append({"params": m["params"], "digest": m["digest"], "file": m["file"], "state": state,
                    "error": last.get(m["digest"], {}).get("error") if state == "failed" else None})
    return out
