"""In-process lockstep runs: the world and every robot's planner in one process, no network.

The multi-process runs over Zenoh do exactly the same per tick (observe → plan → step), only with the
observations and commands crossing the wire; a test holds the two to identical trajectories.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from swarm.contracts import Plan, VelocityCommand
from swarm.core.report import collision_totals
from swarm.core.scenario import Scenario
from swarm.core.seeding import robot_rng
from swarm.core.simulation import Event, RobotStats, World
from swarm.planning.planners import Planner, make_planner

__all__ = ["EpisodeResult", "build_planners", "command_of", "run_episode"]


@dataclass
class EpisodeResult:
    scenario: str
    seed: int
    ticks: int
    outcome: str
    stats: dict[str, RobotStats]
    plan_seconds: list[float] = field(default_factory=list)
    trajectories: dict[str, np.ndarray] = field(default_factory=dict)  # robot id → (ticks+1, 2)
    events: list[Event] = field(default_factory=list)

    @property
    def caught(self) -> bool:
        return self.outcome == "caught"

    @property
    def collisions_obstacle(self) -> int:
        return collision_totals(self.stats)["obstacle"]

    @property
    def collisions_robot(self) -> int:
        return collision_totals(self.stats)["robot"]

    @property
    def min_clearance(self) -> float:
        return min((s.min_clearance for s in self.stats.values()), default=float("inf"))


def command_of(plan: Plan) -> np.ndarray | VelocityCommand:
    """What a plan asks of the world: its velocity if it gives one, else its waypoint."""
    return plan.waypoint if plan.velocity is None else VelocityCommand(*plan.velocity)


def build_planners(scenario: Scenario, seed: int) -> dict[str, Planner]:
    return {
        r.id: make_planner(scenario.body(r), r.planner, r.planner_params, robot_rng(seed, r.id))
        for r in scenario.robots
    }


def run_episode(
    scenario: Scenario,
    seed: int | None = None,
    *,
    keep_trajectories: bool = False,
    on_tick: Callable[[World, dict[str, Plan]], None] | None = None,
    on_start: Callable[[World], None] | None = None,
) -> EpisodeResult:
    """Run one seeded episode to its end: ``seed`` (default: the scenario's) seeds the world's noise and every
    robot's planner. ``on_start`` sees the world before the first step, ``on_tick`` the world and the plans after
    each step."""
    seed = scenario.seed if seed is None else seed
    if seed != scenario.seed:
        scenario = scenario.with_overrides(seed=seed)  # the world draws its noise from the run's seed too
    world = World(scenario)
    if on_start is not None:
        on_start(world)
    planners = build_planners(scenario, seed)
    plan_seconds: list[float] = []
    trails = [world.robot_positions.copy()] if keep_trajectories else []
    events: list[Event] = list(world.events)
    while not world.done:
        plans: dict[str, Plan] = {}
        for i, robot_id in enumerate(world.robot_ids):
            if not world.active[i]:
                continue
            observation = world.observe(robot_id)
            started = time.perf_counter()
            plans[robot_id] = planners[robot_id].plan(observation)
            plan_seconds.append(time.perf_counter() - started)
        events.extend(world.step({rid: command_of(p) for rid, p in plans.items()}))
        if keep_trajectories:
            trails.append(world.robot_positions.copy())
        if on_tick is not None:
            on_tick(world, plans)
    trajectories = {}
    if keep_trajectories:
        stacked = np.stack(trails)
        trajectories = {rid: stacked[:, i] for i, rid in enumerate(world.robot_ids)}
    return EpisodeResult(
        scenario=scenario.name,
        seed=seed,
        ticks=world.tick,
        outcome=world.outcome or "running",
        stats=world.stats,
        plan_seconds=plan_seconds,
        trajectories=trajectories,
        events=events,
    )
