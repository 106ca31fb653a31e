"""``swarm.Agent``: a Zenoh agent of one's own in Python, without touching the wire. Subclass it, implement
``plan(observation) -> Plan``, and run it with the flags every agent takes::

    import swarm

    class Straight(swarm.Agent):
        def plan(self, observation):
            ...
            return swarm.Plan(waypoint=...)

    if __name__ == "__main__":
        raise SystemExit(Straight().main())   # --connect --run-id --robot --credentials (or --insecure) ...

It follows every rule our agents follow (the join with its nonce, the token, rejoining, liveliness, the debug
attachment with ``--debug``), because it is our agent process with your ``plan`` in place of the planner.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from swarm.cli.agent_verb import add_agent_flags, agent_verb
from swarm.cli.common import Parser, UsageError
from swarm.contracts import Observation, Plan, RobotBody
from swarm.core.seeding import robot_rng
from swarm.defaults import Exit
from swarm.planning.planners.base import Planner
from swarm.protocol import JoinOk

__all__ = ["Agent"]


class Agent:
    """One robot's agent. ``plan`` is called once per tick with what the robot senses; ``setup`` (optional) once
    the world has granted the robot, with its body and the join reply. ``self.body`` (:class:`swarm.RobotBody`),
    ``self.rng`` (a generator seeded from the run's seed and the robot's id) and ``self.join`` (the world's
    ``join_ok``: dt, bounds, the run's settings) are set before either is called. ``name``: how the world's report
    names this agent (default: the class's name)."""

    name: str | None = None

    def setup(self) -> None:
        """Called once the robot is granted, before its first plan (and again if the agent rejoins)."""

    def plan(self, observation: Observation) -> Plan:
        raise NotImplementedError(f"{type(self).__name__}.plan(observation) -> swarm.Plan")

    def main(self, argv: Sequence[str] | None = None) -> int:
        """Run as the command line says (``--connect --run-id --robot --credentials | --insecure --join-timeout
        --zenoh-config --debug``) until the run ends; the exit code (as ``swarm agent``'s)."""
        prog = type(self).__name__
        parser = Parser(prog=prog, description=f"{prog}: drive one robot of a swarm run (swarm.Agent).")
        add_agent_flags(parser)
        args = parser.parse_args(argv)
        try:
            return agent_verb(args, driver=self._driver, name=self.name or prog)
        except UsageError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return Exit.USAGE
        except PlanError as exc:  # the contract broken: one line (an error inside plan keeps its traceback)
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return Exit.FAILED
        except KeyboardInterrupt:
            return Exit.INTERRUPTED

    def _driver(self, join: JoinOk) -> Planner:
        robot = join.robot
        self.join = join
        self.body = RobotBody(
            robot.id, robot.radius, robot.moving_step, join.dt, tuple(join.bounds), robot.sensor_range
        )
        self.rng = robot_rng(int(join.seed), robot.id)
        self.setup()
        return _Planned(self)


class PlanError(TypeError):
    """``plan`` answered something that is not a :class:`swarm.Plan`."""


class _Planned(Planner):
    """The agent process's planner: the user's ``plan``."""

    name = "swarm.Agent"

    def __init__(self, agent: Agent):
        super().__init__(agent.body, None, agent.rng)
        self.agent = agent

    def plan(self, observation: Observation) -> Plan:
        plan = self.agent.plan(observation)
        if not isinstance(plan, Plan):
            raise PlanError(
                f"{type(self.agent).__name__}.plan returned {type(plan).__name__} at tick {observation.tick}, "
                "not a swarm.Plan"
            )
        plan.waypoint = np.asarray(plan.waypoint, dtype=float)
        return plan
