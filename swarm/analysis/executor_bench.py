"""``swarm perf sweep``: a sweep's runs per second on each executor at equal cores — the local process pool, a
local Ray cluster, a local Dask cluster — and whether they gave the same rows."""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from swarm.analysis.executors import open_executor
from swarm.analysis.sweeps import run_config, sweep_from_table

__all__ = ["executor_benchmark"]


def executor_benchmark(
    scenario: str | Path, runs: int, jobs: int, executors: Sequence[str], repeat: int = 3
) -> dict[str, Any]:
    """``runs`` seeds of ``scenario`` on each executor of ``jobs`` workers, ``repeat`` times, the executors
    alternated within each repeat so that a change in the machine's load falls on each alike.

    Timed: from the first task submitted to the last result back — the local pool's start (spawning its workers)
    included; a cluster's start (``ray.init``, a Dask ``LocalCluster``) is not, as a cluster is usually up before a
    sweep joins it, and is reported apart. Every executor's workers import the package and load the SOMA kernel on
    their first run, inside the timing."""
    path = Path(scenario)
    sweep = sweep_from_table({"seeds": {"count": runs}, "grid": {"scenario": [str(path.resolve())]}}, str(path), Path())
    tasks = sweep.runs()
    rates: dict[str, list[float]] = {kind: [] for kind in executors}
    starts: dict[str, list[float]] = {kind: [] for kind in executors}
    rows: dict[str, list[Any]] = {}
    for _ in range(repeat):
        for kind in executors:
            began = time.perf_counter()
            executor = open_executor(kind, jobs)
            try:
                ready = time.perf_counter()
                results = dict(executor.map_unordered(run_config, tasks))
                ended = time.perf_counter()
            finally:
                executor.close()
            starts[kind].append(ready - began)
            rates[kind].append(runs / (ended - ready))
            rows.setdefault(kind, [results[i] for i in range(len(tasks))])
    medians = {kind: statistics.median(values) for kind, values in rates.items()}
    first = executors[0]
    return {
        "scenario": str(path),
        "runs": runs,
        "jobs": jobs,
        "repeat": repeat,
        "executors": {
            kind: {
                "runs_per_s": medians[kind],
                "runs_per_s_each": rates[kind],
                "start_s": statistics.median(starts[kind]),
                "ratio_to_" + first: medians[kind] / medians[first],
                # each repeat's against the reference's of the same repeat: a load that drifts between repeats
                # falls on both sides of each ratio
                "ratio_each": [rate / reference for rate, reference in zip(rates[kind], rates[first])],
            }
            for kind in executors
        },
        "same_rows": all(r == rows[first] for r in rows.values()),
    }
