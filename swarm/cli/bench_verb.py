"""``swarm bench``: Monte-Carlo runs of a scenario in-process, one planner or several compared."""

from __future__ import annotations

import argparse
import sys

from swarm.cli import render_verb
from swarm.cli import scenario_args as scenarios
from swarm.cli.common import UsageError, check_writable, positive_int, write_json
from swarm.cli.flags import add_scenario_flags
from swarm.cli.planners import resolve_planners

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    bench = verbs.add_parser(
        "bench",
        help="Monte-Carlo runs of a scenario in-process (no network)",
        description="Run N seeded runs of SCENARIO on the pure core and summarise them.",
    )
    bench.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml)")
    bench.add_argument("--runs", type=positive_int, default=20, help="number of runs (default 20)")
    bench.add_argument("--jobs", type=positive_int, default=1, help="worker processes (default 1)")
    add_scenario_flags(
        bench,
        seed="first seed; run i uses seed+i (default: the scenario's seed)",
        planner="drive every robot with this planner, or compare several: soma,orca,potential,greedy",
    )
    bench.add_argument("--report", metavar="PATH", default=None, help="write the JSON report here")
    bench.add_argument("--quiet", action="store_true", help="no progress output")
    bench.add_argument(
        "--record",
        metavar="PATH",
        default=None,
        help="write a Rerun .rrd: all runs' trajectories overlaid (Fig. 7) and steps per run (Fig. 8)",
    )
    render_verb.add_picture_flags(bench)
    bench.set_defaults(func=bench_verb)


def bench_verb(args: argparse.Namespace) -> int:
    from swarm.analysis.bench import format_summary, progress_printer, run_bench

    scenario = scenarios.load(args, warn=True, planner=False)
    planners = resolve_planners(args.planner)
    check_writable(args.record, "recording")
    pictures = render_verb.picture_options(args)
    if pictures is not None and (args.runs > 1 or len(planners) > 1):
        flag = "--gif" if args.gif else "--mp4"
        raise UsageError(f"{flag} draws one run: add --runs 1 and at most one planner")
    if len(planners) > 1:
        if args.record:
            raise UsageError("--record takes one planner; run each planner on its own to record it")
        from swarm.analysis.bench import format_comparison

        summaries = {}
        for name in planners:
            if not args.quiet:
                print(f"{name}:", file=sys.stderr)
            progress = None if args.quiet else progress_printer(label=f"runs ({name})")
            summaries[name] = run_bench(
                scenario.with_planner(name), args.runs, seed=args.seed, jobs=args.jobs, progress=progress
            )
        print(f"{scenario.name}: {args.runs} seeds from {summaries[planners[0]]['base_seed']}")
        print(format_comparison(summaries))
        write_json(args.report, {"scenario": scenario.name, "runs": args.runs, "planners": summaries})
        if args.report:
            print(f"report: {args.report}")
        return 0
    if planners:
        scenario = scenario.with_planner(planners[0])
    progress = None if args.quiet else progress_printer()
    paths: dict | None = {} if args.record else None
    summary = run_bench(scenario, args.runs, seed=args.seed, jobs=args.jobs, progress=progress, trajectories=paths)
    print(format_summary(summary))
    write_json(args.report, summary)
    if args.report:
        print(f"report: {args.report}")
    if args.record:
        import numpy as np

        from swarm.recording.bench_recording import record_bench

        longest = max((r["steps"] for r in summary["per_run"]), default=0)
        times = np.arange(longest + 1) * scenario.dt
        bodies = {f"obstacle {o.id}": o.motion.positions(times) for o in scenario.obstacles}
        bodies.update({f"target {t.id}": t.motion.positions(times) for t in scenario.targets})
        try:
            record_bench(args.record, summary, paths, bodies)
        except (OSError, RuntimeError) as exc:  # rerun reports a file it cannot create as a RuntimeError
            raise UsageError(f"cannot write recording {args.record}: {exc}") from None
        print(f"recording: {args.record} (open it with: rerun {args.record})")
    if pictures is not None:
        from swarm.recording.run_frames import frames_of_run

        # the bench's one run once more, in this process, its frames kept: the same seed, the same trajectories
        scene, frames, _ = frames_of_run(scenario, summary["base_seed"])
        render_verb.write_pictures(scene, frames, pictures)
    return 0
