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
attachment with ``--debug``), because it is our agent process with your ``plan`` in place of the planner. The ROS 2
bridge (``swarm ros2``, swarm/cli/ros2_verb.py) is one: its own flags, a second session opened in ``start``, a
velocity from ROS 2 in ``plan``, closed in ``close``.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from swarm.cli.agent_verb import add_agent_flags, agent_verb
from swarm.cli.common import Parser, UsageError
from swarm.contracts import Observation, Plan, RobotBody
from swarm.core.seeding import robot_rng
from swarm.defaults import Exit
from swarm.log import line_logger
from swarm.planning.planners.base import Planner
from swarm.protocol import JoinOk

__all__ = ["Agent"]


class Agent:
    """One robot's agent. The hooks, in the order they are called:

    - ``add_arguments(parser)``: flags of its own, besides the standard ones (read them in ``self.args``);
    - ``start()``: once, after the flags are parsed and before the world is looked for: open what the agent needs
      (a device, a second session); return an exit code to end there (after saying why with ``self.log``);
    - ``setup()``: once the world has granted the robot, before its first plan (and again after a rejoin);
    - ``plan(observation) -> Plan``: once per tick, with what the robot senses (the one hook to implement);
    - ``close()``: once at the end, whatever the outcome (also after ``start`` returned a code).

    Set before ``setup`` and ``plan``: ``self.body`` (:class:`swarm.RobotBody`), ``self.rng`` (a generator seeded
    from the run's seed and the robot's id) and ``self.join`` (the world's ``join_ok``: dt, bounds, mode, the run's
    settings). ``name``: how the world's report names this agent (default: the class's name)."""

    name: str | None = None
    description: str | None = None  # the --help text (default: one line naming the class)

    args: argparse.Namespace

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add flags of the agent's own to ``parser`` (it already has ``--connect --run-id --robot ...``)."""

    def start(self) -> int | None:
        """Called once before the agent looks for the world; an exit code ends the agent there."""
        return None

    def setup(self) -> None:
        """Called once the robot is granted, before its first plan (and again if the agent rejoins)."""

    def plan(self, observation: Observation) -> Plan:
        raise NotImplementedError(f"{type(self).__name__}.plan(observation) -> swarm.Plan")

    def close(self) -> None:
        """Called once when the agent ends, however it ends."""

    def log(self, text: str) -> None:
        """One line on standard error, ``[<name> <robot>] text``, as every agent process writes them."""
        self._log(text)

    def add_flags(self, parser: argparse.ArgumentParser) -> None:
        """The standard agent flags and the agent's own (``add_arguments``) on ``parser``."""
        add_agent_flags(parser)
        self.add_arguments(parser)

    def main(self, argv: Sequence[str] | None = None) -> int:
        """Run as the command line says (``--connect --run-id --robot --credentials | --insecure --join-timeout
        --zenoh-config --debug`` and the agent's own flags) until the run ends; the exit code (as ``swarm
        agent``'s)."""
        prog = self._name()
        parser = Parser(prog=prog, description=self.description or f"{prog}: drive one robot of a swarm run.")
        self.add_flags(parser)
        return self.run(parser.parse_args(argv))

    def run(self, args: argparse.Namespace, *, prog: str | None = None) -> int:
        """Run with flags already parsed (by ``main``, or by a command line of which this agent is one verb: ``prog``
        names it in error lines)."""
        self.args = args
        self._log = line_logger(f"{self._name()} {args.robot}")
        prog = prog or self._name()
        try:
            code = self.start()
            if code is not None:
                return int(code)
            return agent_verb(args, driver=self._driver, name=self._name(), log=self._log)
        except UsageError as exc:
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return Exit.USAGE
        except PlanError as exc:  # the contract broken: one line (an error inside plan keeps its traceback)
            print(f"{prog}: error: {exc}", file=sys.stderr)
            return Exit.FAILED
        except KeyboardInterrupt:
            return Exit.INTERRUPTED
        finally:
            self.close()

    def _name(self) -> str:
        return self.name or type(self).__name__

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
