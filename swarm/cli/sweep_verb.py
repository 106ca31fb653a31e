"""``swarm sweep``: a sweep file's scenarios × parameters × seeds, run in-process, one row per run."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm.cli.common import UsageError, check_writable
from swarm.cli.flags import add_executor_flags
from swarm.cli.progress import eta_progress

__all__ = ["open_checked_executor", "register"]


def register(verbs: argparse._SubParsersAction) -> None:
    sweep = verbs.add_parser(
        "sweep",
        help="scenarios × parameters × seeds in-process, one row per run (Parquet or CSV); resumes",
        description="Run every scenario × parameter combination × seed of SWEEP (docs/sweeps.md) on the pure core "
        "and append one row per run to the output; the runs whose rows are already there are skipped.",
    )
    sweep.add_argument("sweep", metavar="SWEEP", help="sweep file (.toml)")
    sweep.add_argument(
        "-o",
        "--output",
        metavar="PATH",
        default=None,
        help="rows file, .parquet or .csv (default: SWEEP's name with .parquet, in the current folder)",
    )
    add_executor_flags(sweep)
    sweep.add_argument("--quiet", action="store_true", help="no progress output")
    sweep.set_defaults(func=sweep_verb)


def open_checked_executor(args: argparse.Namespace, kind: str):
    """The executor ``kind`` with the command line's ``--jobs --address --scheduler``; a one-line error if it
    cannot be had."""
    from swarm.analysis.executors import ExecutorUnavailable, open_executor

    if args.address is not None and kind != "ray":
        raise UsageError("--address is Ray's: use it with --executor ray")
    if args.scheduler is not None and kind != "dask":
        raise UsageError("--scheduler is Dask's: use it with --executor dask")
    try:
        return open_executor(kind, args.jobs, address=args.address, scheduler=args.scheduler)
    except ExecutorUnavailable as exc:
        raise UsageError(f"--executor {kind}: {exc}") from None


def sweep_verb(args: argparse.Namespace) -> int:
    from swarm.analysis.result_files import SUFFIXES, ResultFileError
    from swarm.analysis.sweep_runs import run_sweep
    from swarm.analysis.sweeps import SweepError, load_sweep

    output = Path(args.output) if args.output else Path(Path(args.sweep).stem + ".parquet")
    if output.suffix not in SUFFIXES:
        raise UsageError(f"--output {output}: expected a .parquet or .csv file (the suffix chooses the format)")
    check_writable(str(output), "rows")
    try:
        sweep = load_sweep(args.sweep)
    except SweepError as exc:
        raise UsageError(str(exc)) from None
    executor = open_checked_executor(args, args.executor)
    try:
        outcome = run_sweep(sweep, output, executor, None if args.quiet else eta_progress())
    except ResultFileError as exc:
        raise UsageError(str(exc)) from None
    except KeyboardInterrupt:
        print(f"the rows of the runs that ended are in {output}: run the same command to resume", file=sys.stderr)
        raise
    finally:
        executor.close()
    rate = f", {outcome.ran / outcome.seconds:.2f} runs/s" if outcome.ran and outcome.seconds > 0 else ""
    print(
        f"{sweep.source}: {len(sweep.configs)} configs × {len(sweep.seeds)} seeds = {outcome.runs} runs; "
        f"{outcome.skipped} already in {output}; {outcome.ran} run in {outcome.seconds:.1f} s{rate} on "
        f"{executor.label}"
    )
    print(f"rows: {output}")
    return 0
