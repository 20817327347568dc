"""Helpers for tests/test_campaign.py: task functions that the spawned pool workers can import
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
