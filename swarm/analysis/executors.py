"""Where a bench's or a sweep's runs are computed: this process, a pool of local processes, a Ray cluster or a Dask
cluster. Each executor maps a picklable function over tasks (tuples of its arguments) and yields ``(index,
result)`` as runs end, in whatever order they end: a run's result depends on its task alone, never on where it ran.

Ray and Dask are imported only when asked for (the ``cluster`` extra); :class:`ExecutorUnavailable` says how to
install them.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from itertools import islice
from typing import Any

__all__ = ["EXECUTORS", "DaskExecutor", "ExecutorUnavailable", "LocalPool", "RayExecutor", "open_executor"]

EXECUTORS = ("local", "ray", "dask")
CLUSTER_EXTRA = "pip install 'swarm-soma[cluster]'"

Task = tuple[Any, ...]

# the Dask settings of a local cluster's workers: no stack sampling of the running task, no GIL sampling (a
# cluster of one's own keeps its own settings)
QUIET_WORKERS = {"distributed.worker.profile.enabled": False, "distributed.admin.system-monitor.gil.enabled": False}


class ExecutorUnavailable(RuntimeError):
    """An executor whose library is not installed, or whose cluster cannot be reached: the message says which."""


class LocalPool:
    """``jobs`` worker processes on this machine (one: this process itself, no pool)."""

    def __init__(self, jobs: int = 1):
        self.jobs = jobs
        self.label = f"local ({jobs} job{'s' * (jobs != 1)})"

    def map_unordered(self, function: Callable[..., Any], tasks: Sequence[Task]) -> Iterator[tuple[int, Any]]:
        if self.jobs <= 1:
            for index, task in enumerate(tasks):
                yield index, function(*task)
            return
        # spawn, not fork: the parent may have imported libraries that do not survive a fork (e.g. zenoh)
        pool = multiprocessing.get_context("spawn").Pool(self.jobs, initializer=_ignore_interrupts)
        finished = False
        try:
            calls = [(function, index, task) for index, task in enumerate(tasks)]
            yield from pool.imap_unordered(_indexed_call, calls, chunksize=1)
            finished = True
        finally:
            if finished:
                pool.close()
            else:  # stopped early (Ctrl-C, an error, the caller gone): the runs under way are dropped at once
                pool.terminate()
            pool.join()

    def close(self) -> None:
        pass


def _ignore_interrupts() -> None:
    """In a pool's worker: Ctrl-C (SIGINT to the terminal's whole process group) is the parent's to handle, which
    then stops the workers; a worker that took it itself would leave the pool waiting for its result."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _indexed_call(call: tuple[Callable[..., Any], int, Task]) -> tuple[int, Any]:
    function, index, task = call
    return index, function(*task)


class RayExecutor:
    """Tasks on a Ray cluster: the one this process is already connected to, the one at ``address`` (``auto``, a
    head node's ``host:port`` or ``ray://host:10001``), or else a local one of ``jobs`` CPUs started here and shut
    down on :meth:`close`. Every worker needs this package installed (and the scenarios' map files)."""

    def __init__(self, jobs: int = 1, address: str | None = None):
        try:
            import ray
        except ImportError:
            raise ExecutorUnavailable(f"the Ray executor needs Ray: {CLUSTER_EXTRA}") from None
        self.ray = ray
        self.owned = not ray.is_initialized()
        if self.owned:
            options: dict[str, Any] = {"address": address} if address else {"num_cpus": jobs}
            try:
                ray.init(**options, include_dashboard=False, log_to_driver=False, logging_level="ERROR")
            except (ConnectionError, RuntimeError, ValueError) as exc:
                raise ExecutorUnavailable(f"cannot reach a Ray cluster at {address}: {exc}".splitlines()[0]) from None
        self.cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        self.label = f"ray ({address or 'local'}, {self.cpus} CPUs)"

    def map_unordered(self, function: Callable[..., Any], tasks: Sequence[Task]) -> Iterator[tuple[int, Any]]:
        remote = self.ray.remote(num_cpus=1)(function)
        # a bounded window of tasks in flight keeps every CPU busy while Ctrl-C leaves little to cancel
        window = 4 * self.cpus
        queued = iter(enumerate(tasks))
        running: dict[Any, int] = {}
        try:
            while True:
                for index, task in list(islice(queued, window - len(running))):
                    running[remote.remote(*task)] = index
                if not running:
                    return
                done, _ = self.ray.wait(list(running), num_returns=1)
                for ref in done:
                    yield running.pop(ref), self.ray.get(ref)
        finally:
            for ref in running:
                self.ray.cancel(ref)

    def close(self) -> None:
        if self.owned:
            self.ray.shutdown()


class DaskExecutor:
    """Tasks on a Dask cluster: the scheduler at ``scheduler`` (``tcp://host:8786``), or else a local cluster of
    ``jobs`` single-threaded worker processes started here and closed on :meth:`close`. Every worker needs this
    package installed (and the scenarios' map files)."""

    def __init__(self, jobs: int = 1, scheduler: str | None = None):
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise ExecutorUnavailable(f"the Dask executor needs dask.distributed: {CLUSTER_EXTRA}") from None
        self.cluster = None
        try:
            if scheduler:
                self.client = Client(scheduler, timeout=30)
            else:
                import dask

                # processes, one thread each: a run holds the GIL, as in the local pool; without the worker's
                # statistical profiler, which samples the running task's stack every 10 ms and took that GIL from
                # it (measured: +12 to +32 % runs/s, 3 alternated sweeps of 100 runs of paper.toml on 2 workers)
                with dask.config.set(QUIET_WORKERS):
                    self.cluster = LocalCluster(
                        n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None
                    )
                self.client = Client(self.cluster)
        except (OSError, TimeoutError) as exc:
            raise ExecutorUnavailable(f"cannot reach a Dask scheduler at {scheduler}: {exc}".splitlines()[0]) from None
        workers = self.client.scheduler_info().get("workers", {})
        self.label = f"dask ({scheduler or 'local'}, {len(workers)} workers)"

    def map_unordered(self, function: Callable[..., Any], tasks: Sequence[Task]) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        if not tasks:
            return
        # pure=False: two equal tasks are two runs, never one result shared
        submitted = self.client.map(function, *zip(*tasks), pure=False)
        index_of = {future.key: index for index, future in enumerate(submitted)}
        try:
            for future in as_completed(submitted):
                yield index_of[future.key], future.result()
        finally:
            self.client.cancel(submitted)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def open_executor(
    kind: str, jobs: int = 1, *, address: str | None = None, scheduler: str | None = None
) -> LocalPool | RayExecutor | DaskExecutor:
    """The executor named ``kind`` (one of :data:`EXECUTORS`); close it when done."""
    if kind == "local":
        return LocalPool(jobs)
    if kind == "ray":
        return RayExecutor(jobs, address)
    if kind == "dask":
        return DaskExecutor(jobs, scheduler)
    raise ValueError(f"unknown executor {kind!r} (known: {', '.join(EXECUTORS)})")
