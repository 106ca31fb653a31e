"""Benchmarks (``swarm perf …``): speed targets are measured here, never asserted in unit tests."""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .observation import Observation, Sensed
from .planners import make_planner
from .planners.base import RobotBody
from .planners.soma import SomaParams
from .seeding import robot_rng

__all__ = ["planner_benchmark", "percentiles_ms"]


def percentiles_ms(seconds: list[float] | np.ndarray) -> dict[str, float]:
    ms = np.asarray(seconds, dtype=float) * 1e3
    return {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)), "mean": float(ms.mean())}


def planner_benchmark(obstacles: int = 10, repeat: int = 500, seed: int = 0, planner: str = "soma") -> dict[str, Any]:
    """Time one plan of a robot (paper sizes: radius 0.8 m, sensor 3.5 m, step 0.3 m) with ``obstacles`` in view.

    The obstacles sit at random places within sensor range (seeded), none overlapping the robot, the target
    34 m away; every call is a full ``plan()`` as an agent makes it (memory, velocity estimates, SOMA).
    """
    rng = np.random.default_rng(seed)
    body = RobotBody("bench", radius=0.8, moving_step=0.3, dt=1.0, bounds=(-100.0, -100.0, 100.0, 100.0))
    radii = rng.uniform(0.3, 1.0, obstacles)
    # surface within 3.5 m of the robot's centre, clearance at least 0.2 m from the robot's surface
    distance = rng.uniform(0.8 + radii + 0.2, 3.5 + radii)
    angle = rng.uniform(0.0, 2 * np.pi, obstacles)
    positions = np.stack([distance * np.cos(angle), distance * np.sin(angle)], axis=1)
    sensed = Sensed(tuple(f"o{k}" for k in range(obstacles)), positions, radii)
    planner_obj = make_planner(body, planner, SomaParams(), robot_rng(seed, "bench"))
    here = np.zeros(2)
    target = np.array([24.0, 24.0])
    warmup = min(50, repeat)
    times = []
    for tick in range(repeat + warmup):
        observation = Observation(tick, float(tick), "bench", here, target, sensed)
        started = time.perf_counter()
        planner_obj.plan(observation)
        elapsed = time.perf_counter() - started
        if tick >= warmup:
            times.append(elapsed)
    return {"planner": planner, "obstacles": obstacles, "repeat": repeat, "plan_ms": percentiles_ms(times)}
