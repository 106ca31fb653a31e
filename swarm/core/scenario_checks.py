"""Warnings about a valid scenario that is most likely wrong: it breaks an assumption of the method, or a robot
starts in contact with a body. Not errors: the scenario still runs. Apart from parsing, since the contact check is
the world's own rule on the scenario's first tick."""

from __future__ import annotations

import numpy as np

from swarm.core.crowd import CrowdMotion
from swarm.core.kinds import EventKind
from swarm.core.motion import Motion
from swarm.core.scenario import Scenario
from swarm.core.simulation import World

__all__ = ["scenario_warnings"]


def scenario_warnings(scenario: Scenario) -> list[str]:
    """Assumptions of the method that a scenario breaks, and robots that start in contact with a body (not errors:
    it still runs).

    Sect. 2.1 of the paper: a robot must be faster than every obstacle (else it cannot avoid them) and than its
    target (else it cannot catch it). Speeds are the largest over the run, sampled at each tick.
    """
    warnings: list[str] = []
    if not scenario.robots:
        return warnings
    times = np.arange(min(scenario.max_ticks, 100_000) + 1, dtype=float) * scenario.dt
    slowest = min(r.moving_step for r in scenario.robots) / scenario.dt

    def top_speed(motion: Motion) -> float:
        if motion.stateful:
            return float(getattr(motion, "speed", 0.0))
        path = motion.positions(times)
        return float(np.hypot(*np.diff(path, axis=0).T).max() / scenario.dt) if len(path) > 1 else 0.0

    outrun = "the method assumes robots outrun obstacles (paper, Sect. 2.1)"
    fast_walkers = []
    for obstacle in scenario.obstacles:
        speed = top_speed(obstacle.motion)
        if speed < slowest:
            continue
        if isinstance(obstacle.motion, CrowdMotion):  # one line for the crowd, not one per member
            fast_walkers.append((obstacle.id, speed))
            continue
        warnings.append(
            f"{scenario.source}: obstacle {obstacle.id} reaches {speed:.3g} m/s, not slower than the slowest "
            f"robot ({slowest:.3g} m/s): {outrun}"
        )
    if fast_walkers:
        ids = ", ".join(i for i, _ in fast_walkers[:5]) + (", ..." if len(fast_walkers) > 5 else "")
        top = max(speed for _, speed in fast_walkers)
        warnings.append(
            f"{scenario.source}: {len(fast_walkers)} crowd member(s) ({ids}) walk at up to {top:.3g} m/s, not slower "
            f"than the slowest robot ({slowest:.3g} m/s): {outrun}"
        )
    for target in scenario.targets:
        chasers = [r for r in scenario.robots if r.target == target.id]
        if not chasers:
            continue
        speed, fastest = top_speed(target.motion), max(r.moving_step for r in chasers) / scenario.dt
        if speed >= fastest:
            warnings.append(
                f"{scenario.source}: target {target.id} reaches {speed:.3g} m/s, not slower than its fastest "
                f"robot ({fastest:.3g} m/s): it may never be caught"
            )
    return warnings + _start_contacts(scenario)


def _start_contacts(scenario: Scenario) -> list[str]:
    """A robot that starts in contact with a body (a map's occupied cells are refused outright, above): the world
    counts it as a collision at tick 0, so the file is most likely wrong."""
    peer = "robot:"  # how the world's events name a peer
    return [
        f"{scenario.source}: robot {event.robot} starts in contact with "
        f"{'robot ' + event.other[len(peer) :] if event.other.startswith(peer) else 'obstacle ' + event.other} "
        f"({event.detail}): a collision from tick 0"
        for event in World(scenario).events
        if event.kind == EventKind.COLLISION
    ]
