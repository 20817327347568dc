"""Helpers for tests/test_campaign*.py: task functions that the spawned pool workers can import
(``tests/`` is on ``sys.path`` under pytest, and spawned children inherit it), and waits with a deadline."""

from __future__ import annotations

import os
import time
from pathlib import Path


def mark_and_sleep(task: dict) -> str:
    """A stand-in member: write this process's pid to ``task["started"]`` (atomically), sleep
    ``task["seconds"]``, then write ``task["finished"]``. Returns ``"finished"``."""
    started = Path(task["started"])
    tmp = started.with_name(started.name + ".tmp")
    tmp.write_text(str(os.getpid()))
    os.replace(tmp, started)
    time.sleep(task["seconds"])
    Path(task["finished"]).write_text(str(os.getpid()))
    return "finished"


def wait_until(condition, timeout: float, interval: float = 0.02) -> bool:
    """Poll ``condition()`` until it is true or ``timeout`` seconds have passed; its last value."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() >= deadline:
            return bool(condition())
        time.sleep(interval)
    return True


def join_within(process, timeout: float):
    """Join a ``multiprocessing.Process`` for at most ``timeout`` seconds; its exit code (None if it has not
    been collected by then). Loops because another thread (the pool's manager) may be collecting it at the
    same moment, when a join can return before the exit code is recorded."""
    deadline = time.monotonic() + timeout
    while process.exitcode is None and time.monotonic() < deadline:
        process.join(min(0.1, max(0.0, deadline - time.monotonic())))
    return process.exitcode


def _toy_study_class():
    from saltation.campaign.study import Command, Coordinate, Study

    def add_arguments(p):
        p.add_argument("dir")

    def run(args):
        print(f"toy {args.dir}")
        return 0

    class ToyStudy(Study):
        """A study for the tests, loaded by import path (``campaign_helpers:ToyStudy``): it names sigma_phi
        ``width``, holds run.duration as a scalar coordinate and adds the largest steady flux to a summary."""

        name = "toy"
        dimensions = {"grains.size.sigma_phi": Coordinate("width", "1", "the toy's name for sigma_phi")}
        fixed_coordinates = {"run.duration": Coordinate("duration", "s", "run.duration (fixed)")}
        statistics_variables = ("largest_flux",)

        def summary_statistics(self, ds):
            ds = ds.drop_vars([v for v in self.statistics_variables if v in ds.variables])
            largest = ds["total_flux"].sel(window="steady").max()
            return ds.assign(largest_flux=largest.assign_attrs(units="m^2/s", long_name="largest steady Q"))

        def commands(self):
            return [Command("toy-count", "print the folder", add_arguments, run, read_only=True)]

    return ToyStudy


ToyStudy = _toy_study_class()
