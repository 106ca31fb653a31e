"""``swarm perf tick|world|flood|record``: benchmarks of runs over Zenoh on loopback."""

from __future__ import annotations

import argparse
import json

from swarm import defaults
from swarm.cli.common import UsageError, non_negative_int, positive_float, positive_int
from swarm.cli.flags import add_load_flags
from swarm.cli.planners import one_planner

__all__ = ["register"]


def register(perf_verbs: argparse._SubParsersAction) -> None:
    tick = perf_verbs.add_parser(
        "tick",
        help="ticks per second of a lockstep run over Zenoh",
        description="World + one agent process per robot on loopback (circle-swap load): "
        "ticks/s, tick latency, start-up time and memory per robot.",
    )
    add_load_flags(tick, robots=10)
    tick.add_argument("--insecure", action="store_true", help="without credentials (to measure what they cost)")
    tick.add_argument(
        "--agent-start",
        choices=("fork", "spawn"),
        default="fork",
        help="fork agents from the agent template as swarm run does (default), or spawn each (to compare)",
    )
    tick.add_argument(
        "--planner",
        metavar="NAME",
        help="every robot's planner instead of the scenario's (greedy: what a tick costs with next to no planning)",
    )
    tick.set_defaults(func=perf_tick)
    world_perf = perf_verbs.add_parser(
        "world",
        help="the world's own capacity: ticks/s with one process answering for every robot",
        description="The real world process over Zenoh on loopback (an --insecure run: with credentials every robot "
        "is its own Zenoh user and may drive only itself, so one process could not join as all of them) and ONE "
        "load process that joins as all N robots and answers every sense at once with a waypoint (no planning): "
        "ticks/s, tick p50/p99, and the world's CPU time per robot per tick (every thread of the world process, "
        "from its first tick to its end).",
    )
    add_load_flags(world_perf, robots=100)
    world_perf.add_argument(
        "--spacing",
        type=positive_float,
        metavar="METRES",
        help="robots at least this far apart along the circle (default 2.5: within their neighbours' sensor "
        "range; 6: each far from everybody)",
    )
    world_perf.add_argument(
        "--obstacles",
        type=non_negative_int,
        default=0,
        metavar="N",
        help="N disc obstacles (0.4 m) beside the circle (default 0)",
    )
    world_perf.add_argument(
        "--walls",
        type=non_negative_int,
        default=0,
        metavar="N",
        help="N walls (1.5 m long, 0.1 m thick) beside the circle (default 0)",
    )
    world_perf.set_defaults(func=perf_world)
    flood = perf_verbs.add_parser(
        "flood",
        help="tick rate of a run flooded with bad commands",
        description="An authenticated lockstep run (circle-swap load) with and without one process putting bad "
        "commands on a robot's key as fast as it can, in interleaved pairs: ticks/s, and what the world read.",
    )
    flood.add_argument("--robots", type=positive_int, default=5)
    flood.add_argument("--ticks", type=positive_int, default=300)
    flood.add_argument("--repeat", type=positive_int, default=3, help="pairs of runs (plain, flooded)")
    flood.add_argument("--rate", type=float, default=0.0, help="bad commands a second (default 0: as fast as it can)")
    flood.add_argument("--json", action="store_true", help="print JSON")
    flood.set_defaults(func=perf_flood)
    rec = perf_verbs.add_parser(
        "record",
        help="cost of recording a run (time and file size)",
        description="A circle-swap load without and with a recorder, in pairs: median wall times from launch to "
        "exit, the ticking phase alone, CPU, .rrd size. --load agents: swarm run, one agent process per robot, "
        "every robot planning every tick; --load world: the world with one process answering for every robot "
        "(as swarm perf world), which a thousand robots need on a small machine.",
    )
    rec.add_argument("--robots", type=positive_int, default=5)
    rec.add_argument("--ticks", type=positive_int, default=200)
    rec.add_argument(
        "--map-every",
        type=non_negative_int,
        default=None,
        help=f"--load agents: each robot's imaginary map every K ticks (default {defaults.MAP_EVERY})",
    )
    rec.add_argument("--repeat", type=positive_int, default=3, help="pairs of runs (plain, recorded), interleaved")
    rec.add_argument(
        "--load",
        choices=("agents", "world"),
        default="agents",
        help="what drives the robots: an agent process each (default), or one process for all (no planning data)",
    )
    rec.add_argument("--json", action="store_true")
    rec.set_defaults(func=perf_record)


def perf_tick(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import tick_benchmark

    try:
        result = tick_benchmark(
            args.robots,
            args.ticks,
            step_timeout=args.step_timeout,
            insecure=args.insecure,
            scenario_file=args.scenario,
            agent_start=args.agent_start,
            planner=None if args.planner is None else one_planner(args.planner),
        )
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
    else:
        ms, floor, pss = result["tick_ms"] or {}, result["floor"], result["pss_mb_per_robot"] or {}
        run_plan = result["breakdown_ms"]["agent_plan"] or {}
        print(
            f"{result['robots']} robots, {result['ticks']} ticks: {result['ticks_per_s']:.1f} ticks/s, "
            f"tick p50 {ms.get('p50', float('nan')):.1f} ms p99 {ms.get('p99', float('nan')):.1f} ms; "
            f"floor {floor['floor_ms']:.1f} ms ({result['robots']} x plan p50 {floor['plan_ms']['p50']:.2f} ms / "
            f"{floor['cores']} cores), tick p50 / floor {result['tick_over_floor'] or float('nan'):.2f}; "
            f"the agents' plans in the run p50 {run_plan.get('p50', float('nan')):.2f} ms "
            f"({result['run_plan_over_alone'] or float('nan'):.2f} x alone); "
            f"launch to first tick {result['startup_s']:.2f} s; PSS per agent median "
            f"{pss.get('median', float('nan')):.1f} MB, max {pss.get('max', float('nan')):.1f} MB "
            f"({result['rss_mb_per_robot']:.0f} MB RSS peak)"
        )
    return 0


def perf_world(args: argparse.Namespace) -> int:
    from swarm.analysis.world_bench import world_benchmark
    from swarm.core.scenario import MAX_BODIES

    try:
        if args.scenario and (args.spacing is not None or args.obstacles or args.walls):
            raise UsageError("--spacing, --obstacles and --walls shape the circle swap: not with --scenario")
        if args.obstacles + args.walls > MAX_BODIES:
            raise UsageError(
                f"--obstacles and --walls: at most {MAX_BODIES} together (a scenario's limit), "
                f"got {args.obstacles + args.walls}"
            )
        result = world_benchmark(
            args.robots,
            args.ticks,
            step_timeout=args.step_timeout,
            scenario_file=args.scenario,
            spacing=args.spacing,
            obstacles=args.obstacles,
            walls=args.walls,
        )
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
    else:
        ms, cpu = result["tick_ms"] or {}, result["world_cpu_us_per_robot_tick"]
        print(
            f"{result['robots']} robots, {result['ticks']} ticks: {result['ticks_per_s']:.1f} ticks/s, "
            f"tick p50 {ms.get('p50', float('nan')):.1f} ms p99 {ms.get('p99', float('nan')):.1f} ms, "
            f"world CPU {cpu if cpu is not None else float('nan'):.1f} us per robot per tick, "
            f"{result['missed_ticks']} missed"
        )
    return 0


def perf_flood(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import flood_benchmark

    result = flood_benchmark(args.robots, args.ticks, args.repeat, args.rate)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['robots']} robots, {result['ticks']} ticks, {result['repeat']} pairs: "
            f"{result['ticks_per_s_plain']:.1f} ticks/s plain, {result['ticks_per_s_flooded']:.1f} flooded at "
            f"{result['flood_rate']:.0f} bad commands/s (median of pair ratios {result['ratio_paired']:.2f}); "
            f"the world read {result['judged']:.0f}, dropped {result['dropped_unread']:.0f} unread"
        )
    return 0


def perf_record(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import record_benchmark
    from swarm.analysis.world_bench import world_record_benchmark

    try:
        if args.load == "world":
            if args.map_every is not None:
                raise UsageError("--map-every applies to --load agents: the world load sends no planning data")
            result = world_record_benchmark(args.robots, args.ticks, args.repeat)
        else:
            every = defaults.MAP_EVERY if args.map_every is None else args.map_every
            result = record_benchmark(args.robots, args.ticks, every, args.repeat)
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['robots']} robots ({result['load']} load), {result['ticks']} ticks, medians of "
            f"{result['repeat']} interleaved "
            f"pairs: ticking {result['ticking_s_plain']:.2f} s plain, "
            f"{result['ticking_s_recorded']:.2f} s recorded ({100 * result['ticking_overhead']:+.0f} %); "
            "launch to first tick "
            f"{result['startup_s_plain']:.2f} s / {result['startup_s_recorded']:.2f} s; launch to end "
            f"{result['wall_s_plain']:.2f} s / {result['wall_s_recorded']:.2f} s "
            f"({100 * result['wall_overhead']:+.0f} %, "
            f"median of pair ratios {100 * result['wall_overhead_paired']:+.0f} %); CPU of all processes "
            f"{result['cpu_s_plain']:.2f} / {result['cpu_s_recorded']:.2f} s ({100 * result['cpu_overhead']:+.0f} %); "
            f".rrd {result['rrd_mb']:.1f} MB"
        )
    return 0
