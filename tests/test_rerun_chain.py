"""benchmarks/rerun_ensemble.py: the chain of campaigns starts the next one beside the current one once the current
one's runner says that nothing is left to start, never more than two at once, waits where they share a pending
member, and stops starting after a failure. The runners are stand-ins (short Python processes printing the
runner's progress lines); every wait has a deadline."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def chain():
    spec = importlib.util.spec_from_file_location("rerun_ensemble", ROOT / "benchmarks" / "rerun_ensemble.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _runner(log: Path, name: str, tail_after, end_after: float, rc: int = 0) -> list[str]:
    """A stand-in runner: logs its start, prints a progress line, after ``tail_after`` s the tail line (None: never),
    ends after ``end_after`` s with ``rc``, logging its end."""
    tail = tail_after if tail_after is not None else end_after
    say_tail = (f"sys.stderr.write('campaign {name}: 1/2 done, 1 running, 0 left; ETA 0:00:01\\n'); "
                f"sys.stderr.flush()\n") if tail_after is not None else ""
    code = (f"import sys, time\n"
            f"open({str(log)!r}, 'a').write('start {name} %.3f\\n' % time.time())\n"
            f"sys.stderr.write('campaign {name}: 0/2 done, 2 running, 0 left; ETA 0:00:01\\n'); sys.stderr.flush()\n"
            f"time.sleep({tail})\n" + say_tail +
            f"time.sleep({end_after - tail})\n"
            f"open({str(log)!r}, 'a').write('end {name} %.3f\\n' % time.time())\n"
            f"sys.exit({rc})\n")
    return [sys.executable, "-c", code]


def _events(log: Path) -> list[tuple[str, str, float]]:
    return [(w[0], w[1], float(w[2])) for w in (line.split() for line in log.read_text().splitlines())]


def test_the_next_campaign_starts_at_the_tail_and_two_run_at_most(chain, tmp_path):
    log = tmp_path / "log"
    seen_running = []

    def job(name, tail_after, end_after):
        def start(running):
            seen_running.append(len(running))
            return chain.Job(name, _runner(log, name, tail_after, end_after), {name})
        return start

    t0 = time.time()
    rc = chain.run_chain([job("a", 1.0, 6.0), job("b", 0.5, 2.5), job("c", 0.5, 1.0)], poll_s=0.1)
    assert rc == 0 and time.time() - t0 < 60
    ev = {(kind, name): t for kind, name, t in _events(log)}
    assert ev[("start", "b")] >= ev[("start", "a")] + 1.0  # b waited for a's tail line
    assert ev[("start", "b")] < ev[("end", "a")]  # and ran beside a's last member (5 s of it left)
    assert ev[("start", "c")] >= min(ev[("end", "a")], ev[("end", "b")])  # c: not a third at once
    at_once, most = 0, 0
    for kind, _, _ in sorted(_events(log), key=lambda e: e[2]):
        at_once += 1 if kind == "start" else -1
        most = max(most, at_once)
    assert most == 2 and max(seen_running) <= 1


def test_a_campaign_that_shares_a_pending_member_waits_and_a_failure_stops_the_chain(chain, tmp_path):
    log = tmp_path / "log"

    def job(name, pending, tail_after, end_after, rc=0):
        def start(running):
            if any(pending & j.digests_pending for j in running):
                return False
            return chain.Job(name, _runner(log, name, tail_after, end_after, rc), pending)
        return start

    rc = chain.run_chain([job("a", {"x"}, 0.3, 1.5), job("b", {"x", "y"}, None, 0.6, rc=3),
                          job("c", {"z"}, 0.1, 0.2)], poll_s=0.1)
    assert rc == 3
    ev = {(kind, name): t for kind, name, t in _events(log)}
    assert ev[("start", "b")] >= ev[("end", "a")]  # shares "x" with a: waited for a to end
    assert ("start", "c") not in ev  # b failed before its tail: nothing started after it


def test_a_campaign_that_cannot_start_is_reported_and_the_running_one_ends(chain, tmp_path, capsys):
    log = tmp_path / "log"

    def first(running):
        return chain.Job("a", _runner(log, "a", 0.2, 1.5), {"x"})

    def broken(running):
        raise FileNotFoundError("no campaign named 'b'")

    def never(running):  # pragma: no cover - must not be asked
        raise AssertionError("a campaign after a failure was asked to start")

    t0 = time.time()
    rc = chain.run_chain([first, broken, never], poll_s=0.1)
    assert rc == 1 and time.time() - t0 < 60
    ev = {(kind, name) for kind, name, _ in _events(log)}
    assert ("end", "a") in ev  # the running campaign was waited for, not left with a broken pipe
    out = capsys.readouterr().out
    assert "could not be started" in out and "no campaign named 'b'" in out


def test_a_jobs_pending_members_shrink_as_their_records_appear(chain, tmp_path):
    job = chain.Job("a", [sys.executable, "-c", "pass"], {"d1", "d2"}, target=tmp_path)
    deadline = time.time() + 30
    while job.poll() is None:
        assert time.time() < deadline
        time.sleep(0.05)
    assert job.pending() == {"d1", "d2"}
    import netCDF4

    from saltation.campaign.records import record_path
    path = record_path(tmp_path, "d1")
    path.parent.mkdir(parents=True)
    with netCDF4.Dataset(path, "w") as nc:
        nc.setncattr("record", 1)  # what campaign/records.py: has_record reads
    assert job.pending() == {"d2"}
