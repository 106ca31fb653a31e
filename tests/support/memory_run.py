"""Whole runs in one thread on an in-memory network: the world's loop and rules, and agents built on the same
AgentCore as our agent processes, on a virtual clock. No sockets, no processes, no sleeping."""

from __future__ import annotations

from dataclasses import dataclass, field

from swarm.core.scenario import Scenario
from swarm.protocol import Join, JoinOk, Keys, decode, encode
from swarm.protocol.messages import Error
from swarm.session.agent import AgentCore, AgentSettings
from swarm.session.memory import MemoryNetwork
from swarm.session.transport import Sample
from swarm.session.world_host import WorldHost, WorldSettings
from swarm.session.world_loop import WorldLoop

__all__ = ["MemoryAgent", "MemoryRun"]


class MemoryAgent:
    """An agent that reacts as ours do: joins, then answers every sense with its planner's command."""

    def __init__(self, network: MemoryNetwork, run_id: str, robot: str, *, debug: bool = False, pid: int = 1):
        self.network, self.keys, self.robot = network, Keys(run_id), robot
        self.core = AgentCore(AgentSettings(run_id, robot, debug=debug, map_every=5), pid=pid)
        self.transport = network.transport()
        self.transport.subscribe(self.keys.sense(robot), self._on_sense)
        self.put = self.transport.publisher(self.keys.cmd(robot))
        self.refusal: str | None = None
        self.token = None
        self.silent = False  # joined, but answers nothing (a hung agent)
        network.query(self.keys.join(robot), self.core.join_request(), self._on_reply)

    def _on_reply(self, payload: bytes) -> None:
        try:
            self.core.accept_join_reply(payload)
        except Exception as exc:
            self.refusal = str(exc)
            return
        self.token = self.transport.declare_token(self.keys.alive(self.robot))

    def _on_sense(self, sample: Sample) -> None:
        if self.silent or self.core.join is None:
            return
        answer = self.core.on_sense(sample.payload)
        if answer is not None:
            self.put(*answer)

    def leave(self) -> None:
        if self.token is not None:
            self.token.undeclare()


@dataclass
class MemoryRun:
    scenario: Scenario
    settings: WorldSettings = field(default_factory=lambda: WorldSettings(run_id="mem", trajectories=True))
    seed: int | None = None
    network: MemoryNetwork = field(default_factory=MemoryNetwork)
    logs: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.inbox = self.network.inbox()
        self.world_transport = self.network.transport()
        self.host = WorldHost(
            self.scenario,
            self.scenario.seed if self.seed is None else self.seed,
            self.settings,
            lambda key, payload, attachment, reliable: self.network.put(key, payload, attachment),
            clock=self.inbox.clock,
            log=self.logs.append,
            new_token=iter(f"token-{k}" for k in range(10**6)).__next__,
        )
        self.keys = self.host.keys
        self.loop = WorldLoop(self.host, self.world_transport, self.inbox, self.logs.append)

    def agents(self, *robots: str, debug: bool = False) -> dict[str, MemoryAgent]:
        return {
            r: MemoryAgent(self.network, self.settings.run_id, r, debug=debug, pid=100 + k)
            for k, r in enumerate(robots)
        }

    def run(self):
        """To the end; the outcome."""
        return self.loop.run()

    def run_until(self, condition, limit: int = 10**6) -> bool:
        """Step the world's loop until ``condition()`` holds (True) or the run ends (False)."""
        for _ in range(limit):
            if condition():
                return True
            if not self.loop.step():
                return condition()
        raise AssertionError("the run neither ended nor met the condition")

    def join_by_hand(self, robot: str) -> str:
        """Join ``robot`` as a test's own agent (its token present, nothing answered); the join token."""
        welcome: list[bytes] = []
        self.network.query(self.keys.join(robot), encode(Join(robot=robot)), welcome.append)
        self.run_until(lambda: welcome)
        self.network.transport().declare_token(self.keys.alive(robot))
        return decode(welcome[0], JoinOk).token

    def errors(self) -> list[Error]:
        return [decode(s.payload, Error) for s in self.network.puts if "/errors/" in s.key]

    def puts_on(self, suffix: str) -> list[Sample]:
        return [s for s in self.network.puts if s.key == f"{self.keys.prefix}/{suffix}"]
