"""Monte-Carlo benches on the pure core: N seeded in-process runs of a scenario, summarised."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from swarm.analysis.executors import LocalPool
from swarm.core.episode import EpisodeResult, run_episode
from swarm.core.report import collision_totals, finite_or_none, natural_order, robot_record
from swarm.core.scenario import Scenario

__all__ = ["episode_record", "format_summary", "run_bench", "summarise"]


def episode_record(result: EpisodeResult) -> dict[str, Any]:
    """The per-run entry of a bench report: the run's totals and each robot's record (the one the world's report
    uses too)."""
    stats = list(result.stats.values())
    collisions = collision_totals(result.stats)
    return {
        "seed": result.seed,
        "caught": result.caught,
        "outcome": str(result.outcome),
        "steps": result.ticks,
        "collisions": collisions["obstacle"] + collisions["robot"],
        "collisions_obstacle": collisions["obstacle"],
        "collisions_robot": collisions["robot"],
        "min_clearance": finite_or_none(result.min_clearance),
        "path_length": float(sum(s.path_length for s in stats)),
        "discomfort_ticks": sum(s.discomfort_ticks for s in stats),
        "robot_steps": sum(s.steps for s in stats),
        "detected": sorted(set().union(*(s.detected for s in stats)), key=natural_order),
        "robots": {rid: robot_record(s) for rid, s in result.stats.items()},
    }


def _one_run(
    scenario: Scenario, seed: int, keep_trajectories: bool = False
) -> tuple[dict[str, Any], np.ndarray, dict[str, np.ndarray]]:
    result = run_episode(scenario, seed, keep_trajectories=keep_trajectories)
    return episode_record(result), np.asarray(result.plan_seconds, dtype=np.float64), result.trajectories


def run_bench(
    scenario: Scenario,
    runs: int,
    *,
    seed: int | None = None,
    jobs: int = 1,
    progress: Callable[[int, int], None] | None = None,
    trajectories: dict[int, dict[str, np.ndarray]] | None = None,
) -> dict[str, Any]:
    """Run seeds ``seed, seed+1, …, seed+runs-1`` (default: the scenario's seed) and summarise them.

    Pass a dict as ``trajectories`` to receive every run's robot paths, keyed by seed."""
    base = scenario.seed if seed is None else seed
    seeds = [base + i for i in range(runs)]
    records: list[dict[str, Any] | None] = [None] * runs
    plan_times: list[np.ndarray] = []
    started = time.perf_counter()
    keep = trajectories is not None
    tasks = [(scenario, s, keep) for s in seeds]
    for done, (i, (record, times, paths)) in enumerate(LocalPool(jobs).map_unordered(_one_run, tasks), start=1):
        records[i] = record
        plan_times.append(times)
        if keep:
            trajectories[seeds[i]] = paths
        if progress:
            progress(done, runs)
    summary = summarise(
        [r for r in records if r is not None],
        np.concatenate(plan_times) if plan_times else np.zeros(0),
        dt=scenario.dt,
    )
    summary.update(
        scenario=scenario.name,
        source=scenario.source,
        base_seed=base,
        jobs=jobs,
        dt=scenario.dt,
        planners=sorted({r.planner for r in scenario.robots}),
    )
    summary["moving_step"] = sorted({r.moving_step for r in scenario.robots})
    summary["wall_s"] = round(time.perf_counter() - started, 3)
    return summary


def summarise(records: list[dict[str, Any]], plan_seconds: np.ndarray, dt: float = 1.0) -> dict[str, Any]:
    """The bench report. Besides the paper's measures, CrowdNav's (Chen et al. 2019): ``success`` (caught without a
    contact), ``collision`` (a contact), ``timeout`` (neither) as shares of the runs, ``time_to_goal`` (seconds,
    over successes) and ``discomfort_frequency`` (the share of robot-ticks that came closer than 0.2 m to a body)."""
    caught_steps = [r["steps"] for r in records if r["caught"]]
    clean = [r for r in records if r["caught"] and r["collisions"] == 0]
    touched = sum(1 for r in records if r["collisions"] > 0)
    robot_steps = sum(r["robot_steps"] for r in records)
    clearances = [r["min_clearance"] for r in records if r["min_clearance"] is not None]
    plan_ms = plan_seconds * 1e3

    def stat(values: list[float], how: Callable) -> float | None:
        return float(how(values)) if values else None

    detected_counts: dict[str, int] = {}
    for r in records:
        for body in r["detected"]:
            detected_counts[body] = detected_counts.get(body, 0) + 1
    return {
        "runs": len(records),
        "caught": len(caught_steps),
        "success_rate": len(caught_steps) / len(records) if records else 0.0,
        "collisions": sum(r["collisions"] for r in records),
        "collisions_obstacle": sum(r["collisions_obstacle"] for r in records),
        "collisions_robot": sum(r["collisions_robot"] for r in records),
        "steps": {
            "min": stat(caught_steps, np.min),
            "median": stat(caught_steps, np.median),
            "max": stat(caught_steps, np.max),
        },
        "min_clearance": stat(clearances, np.min),
        "path_length": {
            "median": stat([r["path_length"] for r in records], np.median),
            "mean": stat([r["path_length"] for r in records], np.mean),
        },
        "success": len(clean) / len(records) if records else 0.0,
        "collision": touched / len(records) if records else 0.0,
        "timeout": (len(records) - len(clean) - touched) / len(records) if records else 0.0,
        "time_to_goal": {
            "mean": stat([r["steps"] * dt for r in clean], np.mean),
            "median": stat([r["steps"] * dt for r in clean], np.median),
        },
        "discomfort_frequency": sum(r["discomfort_ticks"] for r in records) / robot_steps if robot_steps else 0.0,
        "plan_ms": {
            "p50": float(np.percentile(plan_ms, 50)) if plan_ms.size else None,
            "p99": float(np.percentile(plan_ms, 99)) if plan_ms.size else None,
            "count": int(plan_ms.size),
        },
        "detected_in_runs": dict(sorted(detected_counts.items(), key=lambda kv: natural_order(kv[0]))),
        "per_run": records,
    }


def format_summary(summary: dict[str, Any]) -> str:
    steps, plan = summary["steps"], summary["plan_ms"]

    def num(value: float | None, fmt: str = "{:.0f}") -> str:
        return "-" if value is None else fmt.format(value)

    rows = [
        ("scenario", f"{summary['scenario']} (moving step {', '.join(f'{m:g}' for m in summary['moving_step'])} m)"),
        ("runs", f"{summary['runs']} (seeds {summary['base_seed']}..{summary['base_seed'] + summary['runs'] - 1})"),
        ("caught", f"{summary['caught']}/{summary['runs']} ({100 * summary['success_rate']:.1f} %)"),
        (
            "collisions",
            f"{summary['collisions']} (obstacle {summary['collisions_obstacle']}, robot {summary['collisions_robot']})",
        ),
        ("steps min/median/max", f"{num(steps['min'])} / {num(steps['median'], '{:g}')} / {num(steps['max'])}"),
        ("min clearance", f"{num(summary['min_clearance'], '{:.3f}')} m"),
        (
            "success/collision/timeout",
            f"{summary['success']:.2f} / {summary['collision']:.2f} / {summary['timeout']:.2f}; time to goal "
            f"{num(summary['time_to_goal']['mean'], '{:.2f}')} s; discomfort {summary['discomfort_frequency']:.2f}",
        ),
        ("plan ms p50/p99", f"{num(plan['p50'], '{:.3f}')} / {num(plan['p99'], '{:.3f}')}"),
        ("detected (runs)", ", ".join(f"{k}:{v}" for k, v in summary["detected_in_runs"].items()) or "none"),
        ("wall time", f"{summary['wall_s']:.1f} s"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def format_comparison(summaries: dict[str, dict[str, Any]]) -> str:
    """One row per planner: success, collisions, steps and time to catch, path, clearance, plan time."""

    def num(value, fmt="{:.0f}"):
        return "-" if value is None else fmt.format(value)

    header = [
        "planner",
        "success",
        "coll. obstacle",
        "coll. robot",
        "steps (median)",
        "time to catch s",
        "path m (median)",
        "min clearance m",
        "plan ms p50",
        "plan ms p99",
    ]
    rows = []
    for name, s in summaries.items():
        dt = s.get("dt", 1.0)
        median = s["steps"]["median"]
        rows.append(
            [
                name,
                f"{100 * s['success_rate']:.0f} % ({s['caught']}/{s['runs']})",
                str(s["collisions_obstacle"]),
                str(s["collisions_robot"]),
                num(median, "{:g}"),
                num(None if median is None else median * dt, "{:g}"),
                num(s["path_length"]["median"], "{:.1f}"),
                num(s["min_clearance"], "{:.3f}"),
                num(s["plan_ms"]["p50"], "{:.3f}"),
                num(s["plan_ms"]["p99"], "{:.3f}"),
            ]
        )
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
    line = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths))  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths])] + [line(r) for r in rows])


def progress_printer(stream=sys.stderr, label: str = "runs") -> Callable[[int, int], None]:
    """A bar on a terminal; on a pipe, a line every 10 %."""
    interactive = stream.isatty()
    last = [-1]

    def show(done: int, total: int) -> None:
        if interactive:
            filled = int(30 * done / total)
            stream.write(f"\r[{'#' * filled}{'.' * (30 - filled)}] {done}/{total} {label}")
            if done == total:
                stream.write("\n")
            stream.flush()
        else:
            decile = int(10 * done / total)
            if decile != last[0]:
                last[0] = decile
                stream.write(f"{done}/{total} {label}\n")
                stream.flush()

    return show
