"""``swarm perf swap``: a circle swap run in-process (the pure core, one thread), in robot-steps per second.

The load users compare simulators by (IR-SIM's and ARGoS's own examples): N robots on a circle swap to the
antipodes, so every path crosses the centre, where all of them meet. A robot-step is one robot planning and moving
for one tick; robots that have arrived stop counting. Collisions are counted as in every run (continuously).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from swarm.core.circle_swap import circle_swap_toml

__all__ = ["swap_benchmark", "swap_toml"]


def swap_toml(robots: int, radius_m: float = 0.5, step: float = 0.3, sensor_range: float = 3.0) -> str:
    """N robots on a circle (swarm scenario circle-swap's rule: 2.5 diameters apart, at least 8 m radius), each with
    its target at the antipode, and time enough for all to cross (three times the straight crossing)."""
    return circle_swap_toml(robots, radius=radius_m, moving_step=step, sensor_range=sensor_range, name=f"swap-{robots}")


def swap_benchmark(robots: int = 100, planner: str = "soma", repeat: int = 3, seed: int = 0) -> dict[str, Any]:
    """``repeat`` runs of the same seeded swap (the same trajectories each time): the median robot-steps per second,
    and what the run did (outcome, ticks, collisions)."""
    from swarm.core.episode import run_episode
    from swarm.core.scenario import load_scenario

    with tempfile.TemporaryDirectory(prefix="swarm-swap-") as tmp:
        path = Path(tmp) / "swap.toml"
        path.write_text(swap_toml(robots))
        scenario = load_scenario(path).with_planner(planner)
    rates, result, steps = [], None, 0
    for _ in range(repeat):
        counted = [0]

        def count(_world, plans, counted=counted):
            counted[0] += len(plans)

        started = time.perf_counter()
        result = run_episode(scenario, seed, on_tick=count)
        elapsed = time.perf_counter() - started
        steps = counted[0]
        rates.append(steps / elapsed)
    assert result is not None
    plan_ms = np.asarray(result.plan_seconds, dtype=float) * 1e3
    return {
        "robots": robots,
        "planner": planner,
        "repeat": repeat,
        "outcome": result.outcome,
        "ticks": result.ticks,
        "robot_steps": steps,
        "robot_steps_per_s": statistics.median(rates),
        "robot_steps_per_s_runs": rates,
        "collisions_obstacle": result.collisions_obstacle,
        "collisions_robot": result.collisions_robot,
        "min_clearance": result.min_clearance,
        "plan_ms_p50": float(np.percentile(plan_ms, 50)) if plan_ms.size else None,
    }
