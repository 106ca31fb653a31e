"""A sweep, run: the runs its rows file does not hold yet, on an executor, each row written as its run ends."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from swarm.analysis.executors import DaskExecutor, LocalPool, RayExecutor
from swarm.analysis.result_files import RowFile
from swarm.analysis.sweeps import Sweep, run_config

__all__ = ["SweepOutcome", "run_sweep"]


@dataclass(frozen=True)
class SweepOutcome:
    runs: int  # in the sweep
    skipped: int  # already in the rows file
    ran: int  # now
    seconds: float  # for those


def run_sweep(
    sweep: Sweep,
    output: str | Path,
    executor: LocalPool | RayExecutor | DaskExecutor,
    progress: Callable[[int, int], None] | None = None,
) -> SweepOutcome:
    """Run every (config, seed) of ``sweep`` that ``output`` has no row of, appending each row as its run ends;
    ``progress(done, to_do)`` after each. Stopped early (Ctrl-C, an error), the rows of the runs that ended stay."""
    rows = RowFile(output, sweep.columns, [config.hash for config in sweep.configs])
    runs = sweep.runs()
    to_do = [(config, seed) for config, seed in runs if (config.hash, seed) not in rows.done]
    started = time.perf_counter()
    try:
        # closing: a run stopped early stops its executor's runs here and now, not when the traceback is freed
        with contextlib.closing(executor.map_unordered(run_config, to_do)) as results:
            for done, (_, row) in enumerate(results, start=1):
                rows.append(row)
                if progress:
                    progress(done, len(to_do))
    finally:
        rows.close()
    return SweepOutcome(len(runs), len(runs) - len(to_do), rows.added, time.perf_counter() - started)
