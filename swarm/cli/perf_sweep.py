"""``swarm perf sweep``: a sweep's runs per second on the local pool, Ray and Dask at equal cores."""

from __future__ import annotations

import argparse
import json

from swarm.cli.common import UsageError, positive_int

__all__ = ["register"]


def register(perf_verbs: argparse._SubParsersAction) -> None:
    sweep = perf_verbs.add_parser(
        "sweep",
        help="a sweep's runs/s on the local pool, Ray and Dask at equal cores (Ray, Dask: the cluster extra)",
        description="RUNS seeds of SCENARIO on each executor with JOBS workers (local clusters for Ray and Dask), "
        "REPEAT times alternated: runs per second (median), each against the first executor's, and whether the "
        "rows were the same.",
    )
    sweep.add_argument("--scenario", metavar="FILE", default="scenarios/paper.toml", help="(default paper.toml)")
    sweep.add_argument("--runs", type=positive_int, default=200, help="runs per executor (default 200)")
    sweep.add_argument("--jobs", type=positive_int, default=2, help="workers of each executor (default 2)")
    sweep.add_argument(
        "--executors", default="local,ray,dask", help="executors to compare, the first the reference (local,ray,dask)"
    )
    sweep.add_argument("--repeat", type=positive_int, default=3, help="sweeps per executor (default 3)")
    sweep.add_argument("--json", action="store_true", help="print JSON")
    sweep.set_defaults(func=perf_sweep)


def perf_sweep(args: argparse.Namespace) -> int:
    from swarm.analysis.executor_bench import executor_benchmark
    from swarm.analysis.executors import EXECUTORS, ExecutorUnavailable
    from swarm.core.scenario import load_scenario

    kinds = [k.strip() for k in args.executors.split(",") if k.strip()]
    unknown = [k for k in kinds if k not in EXECUTORS]
    if not kinds or unknown:
        raise UsageError(f"--executors: expected some of {', '.join(EXECUTORS)}, got {args.executors!r}")
    load_scenario(args.scenario)  # a bad scenario is its one-line error before any cluster starts
    try:
        result = executor_benchmark(args.scenario, args.runs, args.jobs, kinds, args.repeat)
    except ExecutorUnavailable as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{result['runs']} runs of {result['scenario']}, {result['jobs']} workers, {result['repeat']} repeats:")
    for kind, figures in result["executors"].items():
        each = ", ".join(f"{r:.2f}" for r in figures["runs_per_s_each"])
        ratio = figures[f"ratio_to_{kinds[0]}"]
        ratios = ", ".join(f"{r:.3f}" for r in figures["ratio_each"])
        print(
            f"  {kind}: {figures['runs_per_s']:.2f} runs/s (median of {each}), × {ratio:.3f} of {kinds[0]} "
            f"(each repeat: {ratios}); start {figures['start_s']:.2f} s"
        )
    print(f"  same rows on every executor: {'yes' if result['same_rows'] else 'NO'}")
    return 0
