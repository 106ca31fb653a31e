"""``swarm perf planner|swap|lidar|env``: benchmarks of the pure core and the learning environments, in this
process."""

from __future__ import annotations

import argparse
import json

from swarm.cli.common import UsageError, non_negative_int, positive_int
from swarm.cli.planners import resolve_planners

__all__ = ["register"]


def register(perf_verbs: argparse._SubParsersAction) -> None:
    planner = perf_verbs.add_parser(
        "planner", help="time one SOMA plan", description="Time one plan of the SOMA planner (Table 3 parameters)."
    )
    planner.add_argument("--obstacles", type=non_negative_int, default=10, help="obstacles in view (default 10)")
    planner.add_argument("--repeat", type=positive_int, default=500, help="plans to time (default 500)")
    planner.add_argument("--seed", type=non_negative_int, default=0)
    planner.add_argument("--json", action="store_true", help="print JSON")
    planner.set_defaults(func=perf_planner)
    swap = perf_verbs.add_parser(
        "swap",
        help="robot-steps per second of a circle swap in-process",
        description="N robots on a circle swap to the antipodes, run in-process on the pure core (one thread), "
        "each planner in turn: robot-steps per second (median of --repeat runs), collisions.",
    )
    swap.add_argument("--robots", type=positive_int, default=100, help="robots on the circle (default 100)")
    swap.add_argument(
        "--planner", default="soma", help="planner, or several: soma,orca,potential,greedy (default soma)"
    )
    swap.add_argument("--repeat", type=positive_int, default=3, help="runs per planner (default 3)")
    swap.add_argument("--seed", type=non_negative_int, default=0)
    swap.add_argument("--json", action="store_true", help="print JSON lines")
    swap.set_defaults(func=perf_swap)
    lidar = perf_verbs.add_parser(
        "lidar",
        help="time a lidar scan, a world step with lidar robots, a SOMA plan from a scan",
        description="One 360-beam scan against 50 discs, 50 walls and the warehouse map (1000 x 1000 cells); one "
        "world step with N lidar robots in that world; one SOMA plan from a 360-beam scan (paper-lidar).",
    )
    lidar.add_argument("--robots", type=positive_int, default=100, help="lidar robots in the world (default 100)")
    lidar.add_argument("--repeat", type=positive_int, default=200, help="scans to time (default 200)")
    lidar.add_argument("--seed", type=non_negative_int, default=0)
    lidar.add_argument("--json", action="store_true", help="print JSON")
    lidar.set_defaults(func=perf_lidar)
    env = perf_verbs.add_parser(
        "env",
        help="agent-steps per second of the PettingZoo environment (needs the rl extra)",
        description="Every robot an agent of swarm.pettingzoo.parallel_env, uniform random actions: agent-steps per "
        "second (median of --repeat runs) on a circle swap with disc sensors, or with --lidar in the paper's world "
        "with 360-beam lidars.",
    )
    env.add_argument("--robots", type=positive_int, default=16, help="robots, each an agent (default 16)")
    env.add_argument("--steps", type=positive_int, default=2000, help="environment steps per run (default 2000)")
    env.add_argument("--repeat", type=positive_int, default=3, help="runs (default 3)")
    env.add_argument("--lidar", action="store_true", help="360-beam lidars instead of disc sensors")
    env.add_argument("--seed", type=non_negative_int, default=0)
    env.add_argument("--json", action="store_true", help="print JSON")
    env.set_defaults(func=perf_env)


def perf_planner(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import planner_benchmark

    result = planner_benchmark(args.obstacles, args.repeat, seed=args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        ms = result["plan_ms"]
        print(
            f"{result['planner']} with {result['obstacles']} obstacles, {result['repeat']} plans: "
            f"p50 {ms['p50']:.3f} ms, p99 {ms['p99']:.3f} ms, mean {ms['mean']:.3f} ms"
        )
    return 0


def perf_swap(args: argparse.Namespace) -> int:
    from swarm.analysis.swap_bench import swap_benchmark

    for planner in resolve_planners(args.planner):
        result = swap_benchmark(args.robots, planner, args.repeat, seed=args.seed)
        if args.json:
            print(json.dumps(result))
            continue
        runs = ", ".join(f"{r:.0f}" for r in result["robot_steps_per_s_runs"])
        print(
            f"{planner}: circle swap of {result['robots']} robots in-process, {result['outcome']} after "
            f"{result['ticks']} ticks: {result['robot_steps_per_s']:.0f} robot-steps/s (median of {runs}); "
            f"collisions {result['collisions_obstacle'] + result['collisions_robot']}, "
            f"min clearance {result['min_clearance']:.3f} m"
        )
    return 0


def perf_lidar(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import lidar_benchmark

    result = lidar_benchmark(args.repeat, args.robots, seed=args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        scan, step, plan = result["scan_ms"], result["step_ms"], result["plan_ms"]
        print(
            f"one 360-beam scan (50 discs, 50 walls, a 1000 x 1000 map of {result['map_segments']} segments): "
            f"p50 {scan['p50']:.3f} ms, p99 {scan['p99']:.3f} ms\n"
            f"one world step with {result['robots']} lidar robots: p50 {step['p50']:.1f} ms, p99 {step['p99']:.1f} ms\n"
            f"one SOMA plan from a 360-beam scan ({result['plans']} plans of paper-lidar): p50 {plan['p50']:.3f} ms, "
            f"p99 {plan['p99']:.3f} ms"
        )
    return 0


def perf_env(args: argparse.Namespace) -> int:
    try:
        from swarm.rl.env_bench import env_benchmark
    except ImportError as exc:
        raise UsageError(f"swarm perf env needs the rl extra (pip install -e '.[rl]'): {exc}") from None
    result = env_benchmark(args.robots, args.steps, args.repeat, lidar=args.lidar, seed=args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        runs = ", ".join(f"{r:.0f}" for r in result["agent_steps_per_s_runs"])
        cpu_runs = ", ".join(f"{r:.0f}" for r in result["agent_steps_per_cpu_s_runs"])
        print(
            f"PettingZoo parallel env, {result['robots']} robots ({result['sensor']}) on {result['scenario']}, random "
            f"actions: {result['agent_steps_per_s']:.0f} agent-steps/s (median of {runs}); "
            f"{result['agent_steps_per_cpu_s']:.0f} per CPU-second (median of {cpu_runs})"
        )
    return 0
