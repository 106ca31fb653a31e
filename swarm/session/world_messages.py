"""What the world tells an agent about its run: the join reply and the run's info, built from the scenario and the
world as they are now. Pure: the world host sends them."""

from __future__ import annotations

from typing import Any

import numpy as np
from msgspec import UNSET

from swarm.config import to_table
from swarm.core.scenario import Scenario
from swarm.core.simulation import World
from swarm.protocol import Info, InfoObstacle, InfoRobot, InfoShape, InfoTarget, JoinOk, Mode, RobotConfig
from swarm.protocol.convert import info_map, kinematics_message, sensor_message

__all__ = ["info_message", "join_ok_message", "planner_table"]


def planner_table(params: Any) -> dict[str, Any]:
    """A planner's parameters as JSON values: infinities travel as the strings "inf" / "-inf" (JSON has none)."""
    table = to_table(params)
    return {k: (str(v) if isinstance(v, float) and not np.isfinite(v) else v) for k, v in table.items()}


def join_ok_message(
    scenario: Scenario, world: World, *, run_id: str, seed: int, mode: Mode, step_timeout: float,
    tick_period: float, robot: str, token: str,
) -> JoinOk:  # fmt: skip
    """The reply granting ``robot`` to an agent: the run's settings and the robot's own configuration."""
    i = world.index_of(robot)
    spec = scenario.robots[i]
    return JoinOk(
        run_id=run_id,
        token=token,
        seed=seed,
        tick=world.tick,
        dt=scenario.dt,
        bounds=scenario.bounds,
        max_ticks=scenario.max_ticks,
        mode=mode,
        step_timeout=step_timeout,
        tick_period=tick_period,
        robot=RobotConfig(
            **_robot_fields(scenario, world, i), planner={"name": spec.planner, **planner_table(spec.planner_params)}
        ),
    )


def _robot_fields(scenario: Scenario, world: World, i: int) -> dict[str, Any]:
    """Robot i's configuration as both the join reply and the info message carry it (each adds its planner)."""
    spec = scenario.robots[i]
    return dict(
        id=spec.id,
        start=spec.start,
        radius=spec.radius,
        sensor_range=spec.sensor_range,
        moving_step=spec.moving_step,
        target=spec.target,
        catch_radius=scenario.catch_radius_of(spec),
        heading=spec.heading,
        kinematics=kinematics_message(spec.kinematics, float(world.max_speeds[i]), scenario.dt),
        sensor=sensor_message(spec.sensor),
    )


def info_message(scenario: Scenario, world: World, *, run_id: str, seed: int, mode: Mode) -> Info:
    """The run as anyone may ask for it on ``info``: every robot's configuration, the bodies, the map."""
    s = scenario
    return Info(
        run_id=run_id,
        scenario=s.name,
        seed=seed,
        dt=s.dt,
        bounds=s.bounds,
        max_ticks=s.max_ticks,
        mode=mode,
        robots=[InfoRobot(**_robot_fields(s, world, k), planner=r.planner) for k, r in enumerate(s.robots)],
        obstacles=[InfoObstacle(id=o.id, radius=o.radius) for o in s.obstacles],
        targets=[InfoTarget(id=t.id) for t in s.targets],
        shapes=[
            InfoShape(id=shape.id, closed=shape.closed, thickness=shape.thickness, moving=shape.moving)
            for shape in s.shapes
        ]
        or UNSET,
        map=UNSET if s.map is None else info_map(s.map),
    )
