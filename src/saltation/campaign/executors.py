"""Executors: where the members run. They only submit task functions and hand back futures.

- :class:`ProcessExecutor` (the default): a ``concurrent.futures.ProcessPoolExecutor``
  of the spawn context, one member per process, every worker with one numba thread;
  ``workers`` processes (default: all local cores).
- :class:`DaskExecutor`: a Dask distributed cluster, ``distributed.Client(address)``;
  ``address = "local"`` starts a ``distributed.LocalCluster`` of ``workers`` processes
  with one thread each. Dask is the optional extra ``saltation[campaign]``.

Both expose ``submit(fn, arg, key)`` -> future, ``as_completed(futures)``, ``slots``
(members that run at once) and ``close()``; the campaign (``runner.run_campaign``)
does the rest. The campaign folder must be reachable under the same path from every
worker (a shared file system for a cluster of several machines).
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os

from ..core.errors import SceneError


def local_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _init_worker():
    from .tasks import one_thread

    one_thread()


def _running(procs, timeout: float) -> list:
    """Those of ``procs`` that have not exited within ``timeout`` seconds (their sentinels not ready)."""
    import time
    from multiprocessing.connection import wait

    left = list(procs)
    deadline = time.monotonic() + timeout
    while left:
        ready = wait([p.sentinel for p in left], max(0.0, deadline - time.monotonic()))
        left = [p for p in left if p.sentinel not in ready]
        if not ready or time.monotonic() >= deadline:
            break
    return left


class ProcessExecutor:
    """Local processes (spawn context), one member at a time each."""

    kind = "process"

    def __init__(self, workers: int | None = None):
        self.slots = workers or local_cores()
        self._pool = cf.ProcessPoolExecutor(max_workers=self.slots, mp_context=multiprocessing.get_context("spawn"),
                                            initializer=_init_worker)

    def describe(self) -> str:
        return f"{self.slots} local processes"

    def submit(self, fn, arg, key=None):
        return self._pool.submit(fn, arg)

    def as_completed(self, futures):
        return cf.as_completed(futures)

    def close(self, cancel: bool = False):
        """Shut the pool down; with ``cancel`` (an interrupt) also stop the members that are running.

        A stopped member keeps its checkpoints and resumes from the newest one when the campaign is run
        again, so an interrupt leaves no worker computing on behind the user's back. On return the workers
        have exited (SIGTERM, then SIGKILL after 5 s) and the pool's own thread has collected them.
        """
        if not cancel:
            self._pool.shutdown(wait=True)
            return
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        manager = getattr(self._pool, "_executor_manager_thread", None)
        self._pool.shutdown(wait=False, cancel_futures=True)
        # Wait on each worker's sentinel (ready once it has exited), not with Process.join: the pool's
        # manager thread reaps the workers it sees die, and a second reaper can find the pid already gone
        # (is_alive() still True) and signal a pid that may since belong to another process.
        left = _running(procs, 0)
        for p in left:
            p.terminate()
        left = _running(left, 5)
        for p in left:  # still starting up, or ignoring SIGTERM
            p.kill()
        _running(left, 5)
        if manager is not None:
            manager.join(5)  # it collects the dead workers (Process.join) and fails their futures
        if manager is None or not manager.is_alive():
            for p in procs:
                p.join(0)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *_):
        self.close(cancel=exc_type is not None)


class DaskExecutor:
    """A Dask distributed cluster at ``address``, or a new ``LocalCluster`` for ``"local"``."""

    kind = "dask"

    def __init__(self, address: str = "local", workers: int | None = None):
        try:
            import distributed
        except ImportError:
            raise SceneError("--dask", address, "needs the optional dependency dask[distributed]; install "
                                                "saltation[campaign]") from None
        self._distributed = distributed
        self._cluster = None
        self.address = address
        try:
            if address == "local":
                self._cluster = distributed.LocalCluster(n_workers=workers or local_cores(), threads_per_worker=1,
                                                         processes=True, dashboard_address=None)
                self.client = distributed.Client(self._cluster)
            else:
                self.client = distributed.Client(address, timeout="30s")
        except (OSError, TimeoutError) as exc:
            if self._cluster is not None:
                self._cluster.close()
            raise SceneError("--dask", address, f"cannot connect to a Dask scheduler ({exc})") from None
        info = self.client.scheduler_info(n_workers=-1) if _accepts_n_workers(self.client) else \
            self.client.scheduler_info()
        self.slots = max(1, sum(w.get("nthreads", 1) for w in info.get("workers", {}).values()))
        self.client.run(_init_worker)

    def describe(self) -> str:
        where = "a local Dask cluster" if self._cluster is not None else f"the Dask cluster at {self.address}"
        return f"{where} ({self.slots} worker threads)"

    def submit(self, fn, arg, key=None):
        return self.client.submit(fn, arg, key=key, pure=False)

    def as_completed(self, futures):
        return self._distributed.as_completed(futures)

    def close(self, cancel: bool = False):
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()

    def __enter__(self):
        return self

    def __exit__(self, *_):
        self.close()


def _accepts_n_workers(client) -> bool:
    import inspect

    return "n_workers" in inspect.signature(client.scheduler_info).parameters


def make_executor(dask: str | None = None, workers: int | None = None, config: dict | None = None):
    """The executor a campaign runs on: ``dask`` (an address or ``"local"``) wins over the
    campaign's ``[executor]`` section (``config``); the default is :class:`ProcessExecutor`."""
    config = config or {}
    workers = workers or config.get("workers") or None
    if dask is None and config.get("kind") == "dask":
        dask = config.get("address") or "local"
    if dask is not None:
        return DaskExecutor(dask, workers)
    return ProcessExecutor(workers)
