"""A load for measuring the world alone (``swarm perf world``): one process that joins as every robot of a run and
answers each tick's ``sense`` messages all at once, each with a valid waypoint (the moving step, or less, toward the
robot's target; where it is when it has none). No planning: what the world spends is all that is measured.

Pure: messages in, messages out (the shell, ``swarm.agents.load_agent``, carries them over Zenoh)."""

from __future__ import annotations

import secrets
from collections.abc import Iterable

import msgspec
import numpy as np

from swarm.protocol import Info, Join, JoinOk, Keys, Phase, ProtocolError, Status, decode, encode
from swarm.protocol.convert import command

__all__ = ["SwarmLoad"]

STEP_SHARE = 0.99  # of the moving step: a waypoint that far is never clipped


class _Seen(msgspec.Struct):
    """What the load reads of a ``sense``."""

    tick: int
    position: tuple[float, float]
    target: tuple[float, float] | None = None


_SEEN = msgspec.json.Decoder(_Seen)


class SwarmLoad:
    def __init__(self, run_id: str, pid: int | None = None):
        self.keys = Keys(run_id)
        self.pid = pid
        self.robots: list[str] = []
        self.tokens: dict[str, str] = {}
        self.steps: dict[str, float] = {}
        self.answered = 0
        self.ended = False
        self._nonce = secrets.token_hex(8)

    def learn(self, info_payload: bytes) -> list[str]:
        """The run's robots, from the world's ``info``."""
        self.robots = [r.id for r in decode(info_payload, Info).robots]
        return self.robots

    def join_request(self, robot: str) -> bytes:
        """The same bytes for every attempt at ``robot``: a retry after a late reply gets the grant it carried."""
        return encode(Join(robot=robot, pid=self.pid, agent="swarm-perf-world-load", nonce=f"{self._nonce}-{robot}"))

    def joined(self, robot: str, reply: bytes) -> bool:
        """Keep a join's token; False when the world refused (the reply is an error)."""
        try:
            ok = decode(reply, JoinOk)
        except ProtocolError:
            return False
        self.tokens[robot] = ok.token
        self.steps[robot] = float(ok.robot.moving_step)
        return True

    def status(self, payload: bytes) -> None:
        try:
            self.ended = decode(payload, Status).phase == Phase.ENDED
        except ProtocolError:
            pass

    def answer(self, senses: Iterable[tuple[str, bytes]]) -> list[tuple[str, bytes]]:
        """(cmd key, payload) for every (sense key, payload) of a robot this load drives."""
        robots, seen = [], []
        for key, payload in senses:
            robot = self.keys.robot_of(key, "sense")
            if robot in self.tokens:
                robots.append(robot)
                seen.append(_SEEN.decode(payload))
        if not robots:
            return []
        here = np.array([s.position for s in seen], dtype=float)
        there = np.array([s.target if s.target is not None else s.position for s in seen], dtype=float)
        offset = there - here
        distance = np.hypot(offset[:, 0], offset[:, 1])
        reach = np.minimum(distance, STEP_SHARE * np.array([self.steps[r] for r in robots]))
        scale = np.divide(reach, distance, out=np.zeros_like(distance), where=distance > 0)
        waypoints = (here + offset * scale[:, None]).tolist()
        self.answered += len(robots)
        return [
            (self.keys.cmd(r), encode(command(s.tick, w, self.tokens[r]))) for r, s, w in zip(robots, seen, waypoints)
        ]
