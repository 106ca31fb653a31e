"""The facts of a finished run, in the one form every report uses (the world process's and the bench's), and the
statistics they quote."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from swarm.core.simulation import RobotStats

__all__ = ["collision_totals", "finite_or_none", "natural_order", "percentiles", "robot_record"]


def finite_or_none(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


def natural_order(text: str) -> tuple:
    """Sort key that puts obstacle "10" after "9"."""
    return (0, int(text), "") if text.isdigit() else (1, 0, text)


def robot_record(stats: RobotStats) -> dict[str, Any]:
    """What one robot did in a run."""
    return {
        "caught": stats.caught,
        "catch_tick": stats.catch_tick,
        "steps": stats.steps,
        "path_length": stats.path_length,
        "collisions": stats.collisions_obstacle + stats.collisions_robot,
        "collisions_obstacle": stats.collisions_obstacle,
        "collisions_robot": stats.collisions_robot,
        "min_clearance": finite_or_none(stats.min_clearance),
        "missed_ticks": stats.missed_ticks,
        "discomfort_ticks": stats.discomfort_ticks,
        "status": str(stats.status),
        "detected": sorted(stats.detected, key=natural_order),
    }


def collision_totals(stats: Mapping[str, RobotStats]) -> dict[str, int]:
    """Contacts of the whole run; a robot-robot contact is counted by both robots, and once here."""
    return {
        "obstacle": sum(s.collisions_obstacle for s in stats.values()),
        "robot": sum(s.collisions_robot for s in stats.values()) // 2,
    }


def percentiles(values: Iterable[float] | np.ndarray, scale: float = 1.0) -> dict[str, float] | None:
    """p50, p99 and mean of ``values`` × ``scale`` (e.g. 1e3 for seconds to milliseconds); None if empty."""
    a = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float) * scale
    if not a.size:
        return None
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "mean": float(a.mean())}
