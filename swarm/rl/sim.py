"""One run of a scenario, stepped by the environments: some robots driven by actions (the learners), the others by
their scenario planners, the world stepped once per ``step``. Shared by the Gymnasium and PettingZoo environments;
no spaces here, only the world, the planners and the default reward.

Reward of a learner per tick (``default_reward``; pass ``reward=`` to replace it): the metres it came closer to its
target, minus ``COLLISION_PENALTY`` per contact started this tick, plus ``CATCH_BONUS`` when it catches its target.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm.contracts import Observation
from swarm.core.episode import build_planners, command_of
from swarm.core.kinds import EventKind, Outcome, RobotStatus
from swarm.core.scenario import Scenario
from swarm.core.simulation import Event, World

__all__ = ["CATCH_BONUS", "COLLISION_PENALTY", "Reward", "Sim", "Tick", "default_reward"]

COLLISION_PENALTY = 10.0
CATCH_BONUS = 100.0


@dataclass(frozen=True)
class Tick:
    """What one robot's last tick was, for a reward: its distance to its target before and after (NaN without a
    target), the contacts it started and whether it caught its target."""

    robot: str
    distance_before: float
    distance_after: float
    contacts: int
    caught: bool


Reward = Callable[[Tick], float]


def default_reward(tick: Tick) -> float:
    progress = tick.distance_before - tick.distance_after
    reward = progress if np.isfinite(progress) else 0.0
    return float(reward - COLLISION_PENALTY * tick.contacts + (CATCH_BONUS if tick.caught else 0.0))


class Sim:
    def __init__(self, scenario: Scenario, learners: Sequence[str], reward: Reward | None = None):
        ids = [r.id for r in scenario.robots]
        unknown = [r for r in learners if r not in ids]
        if unknown or not learners:
            raise ValueError(f"{scenario.source}: learners {list(learners)} must be robots of it ({', '.join(ids)})")
        self.base, self.learners, self.reward = scenario, tuple(learners), reward or default_reward
        self.scenario = scenario
        self.world: World | None = None

    def reset(self, seed: int) -> None:
        self.scenario = self.base.with_overrides(seed=seed)
        self.world = World(self.scenario)
        planners = build_planners(self.scenario, seed)
        self.planners = {rid: p for rid, p in planners.items() if rid not in self.learners}
        self.velocity = {rid: np.zeros(2) for rid in self.world.robot_ids}

    def observe(self, robot: str) -> Observation:
        return self.world.observe(robot)

    def active(self, robot: str) -> bool:
        return bool(self.world.active[self.world.index_of(robot)])

    def step(self, commands: dict) -> dict[str, float]:
        """One tick: ``commands`` for the learners (robot → waypoint or VelocityCommand; a missing one holds), the
        others planned; each learner's reward."""
        world = self.world
        before = {r: float(world.target_distance_now[world.index_of(r)]) for r in self.learners}
        everyone = dict(commands)
        for rid, planner in self.planners.items():
            if world.active[world.index_of(rid)]:
                everyone[rid] = command_of(planner.plan(world.observe(rid)))
        positions = world.robot_positions.copy()
        events = world.step(everyone)
        moved = (world.robot_positions - positions) / self.scenario.dt
        self.velocity = {rid: moved[i] for i, rid in enumerate(world.robot_ids)}
        return {r: self.reward(self._tick(r, before[r], events)) for r in self.learners}

    def _tick(self, robot: str, before: float, events: list[Event]) -> Tick:
        world = self.world
        contacts = sum(
            1 for e in events if e.kind == EventKind.COLLISION and (e.robot == robot or e.other == "robot:" + robot)
        )
        caught = any(e.kind == EventKind.CATCH and e.robot == robot for e in events)
        return Tick(robot, before, float(world.target_distance_now[world.index_of(robot)]), contacts, caught)

    def info(self, robot: str) -> dict[str, Any]:
        """The environments' ``info`` of a robot: the tick, its status, its contacts so far."""
        stats = self.world.stats[robot]
        return {
            "tick": self.world.tick,
            "status": str(stats.status),
            "collisions": stats.collisions_obstacle + stats.collisions_robot,
        }

    def terminated(self, robot: str) -> bool:
        """The robot is out of the run: its target caught (by itself or a teammate), its agent gone, or the run
        over for every robot (the end rule met, or nobody left)."""
        return self.ends([robot])[0][robot]

    def truncated(self, robot: str) -> bool:
        """The run hit its time limit with the robot still in it."""
        return self.ends([robot])[1][robot]

    def ends(self, robots: Sequence[str]) -> tuple[dict[str, bool], dict[str, bool]]:
        """``terminated`` and ``truncated`` of several robots, the run's outcome evaluated once."""
        outcome, stats = self.world.outcome, self.world.stats
        over = outcome in (Outcome.CAUGHT, Outcome.INCOMPLETE)
        terminated = {r: over or stats[r].status != RobotStatus.ACTIVE for r in robots}
        timeout = outcome == Outcome.TIMEOUT
        return terminated, {r: timeout and not terminated[r] for r in robots}
