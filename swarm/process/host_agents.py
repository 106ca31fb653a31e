"""One host's share of a swarm (``swarm agents``): an agent process per robot, forked from the agent template as
``swarm run`` forks its own, each one's output in its log file (or on our stdout, every line prefixed by its robot),
watched until every one has exited; a stop (Ctrl-C, SIGTERM) stops them all."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from swarm import defaults
from swarm.defaults import Exit
from swarm.log import say
from swarm.process.children import stop_all
from swarm.process.template_client import AgentTemplate, start_agents

__all__ = ["HostAgents", "HostAgentsOptions", "exit_meaning"]

STOP_GRACE = 5.0  # seconds the agents have to leave after a stop, before they are killed


@dataclass(frozen=True)
class HostAgentsOptions:
    connect: str
    run_id: str
    robots: list[str]
    login: list[str]  # ["--credentials", DIR] or ["--insecure"]: every agent's, as swarm agent takes it
    logs: str | None = None  # a directory for agent-<robot>.log files; None: their lines on our stdout
    join_timeout: float = defaults.JOIN_TIMEOUT
    world_grace: float = defaults.WORLD_GRACE
    agent_args: list[str] = field(default_factory=list)  # more flags for every agent (--debug, ...)


def exit_meaning(code: int | None) -> str:
    """What an agent's exit code says (swarm.defaults.Exit), for the summary."""
    if code is None:
        return "still running"
    if code < 0:
        return f"killed by signal {-code}"
    try:
        return {
            Exit.OK: "the run ended",
            Exit.FAILED: "failed",
            Exit.USAGE: "bad flags or credentials",
            Exit.UNREACHABLE: "the world was unreachable, or disappeared",
            Exit.REFUSED: "refused by the world",
            Exit.INTERRUPTED: "stopped",
        }[Exit(code)]
    except ValueError:
        return "failed"


class HostAgents:
    def __init__(self, options: HostAgentsOptions):
        self.options = options
        self.python = [sys.executable, "-m", "swarm.cli"]
        self.agents: dict[str, object] = {}  # robot -> its process (a Popen or a forked child)

    def log_of(self, robot: str) -> str | None:
        return None if self.options.logs is None else str(Path(self.options.logs) / f"agent-{robot}.log")

    def _argv(self, robot: str) -> list[str]:
        o = self.options
        argv = ["agent", "--connect", o.connect, "--run-id", o.run_id, "--robot", robot]
        timing = ["--join-timeout", repr(o.join_timeout), "--world-grace", repr(o.world_grace)]
        return argv + timing + o.login + o.agent_args

    def start(self) -> None:
        """Every robot's agent: forked from one template (its imports made once), or each started on its own where
        the template cannot fork."""
        argvs = {robot: self._argv(robot) for robot in self.options.robots}
        logs = None if self.options.logs is None else {robot: self.log_of(robot) for robot in argvs}
        try:
            template = AgentTemplate(self.python)
        except OSError as exc:
            say(f"[agents] cannot fork agents from a template ({exc}): starting each on its own")
            template = None
        try:
            start_agents(template, self.python, argvs, self.agents.__setitem__, tag="agents", logs=logs)
        finally:
            if template is not None:
                template.close()

    def wait(self, stop_asked: Callable[[], bool]) -> None:
        """Until every agent has exited or a stop is asked."""
        while not stop_asked() and any(process.poll() is None for process in self.agents.values()):
            time.sleep(0.05)

    def stop(self) -> None:
        """Stop every agent still running (SIGTERM, then SIGKILL after STOP_GRACE seconds), and reap them all."""
        stop_all(list(self.agents.values()), grace=STOP_GRACE)

    def codes(self) -> dict[str, int | None]:
        return {robot: process.poll() for robot, process in self.agents.items()}
