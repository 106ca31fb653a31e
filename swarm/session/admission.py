"""Who drives which robot: joins granted or refused, join tokens, agents' liveliness. Pure: the world host asks and
acts on the answers (the world's robots rejoin or are lost there)."""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from msgspec import UNSET

from swarm import defaults
from swarm.core.kinds import RobotStatus
from swarm.protocol import Join, ProtocolError

__all__ = ["Admission", "Change", "Driver", "pid_note"]


@dataclass
class Driver:
    """Who drives a robot: the agent that joined, its token and pid."""

    token: str | None = None
    pid: int | None = None
    agent: str = ""
    nonce: str = ""  # the granted join's nonce: a join repeated with it while the grant is pending gets it again
    alive: bool = False  # its liveliness token is present
    joined_at: float = float("-inf")  # clock time its join was granted
    joins: int = 0
    lost_at: list[float] = field(default_factory=list)  # wall-clock times (epoch s) the world noticed it gone
    lost_ticks: list[int] = field(default_factory=list)  # the ticks at which it was noticed gone
    rejoin_ticks: list[int] = field(default_factory=list)  # the ticks at which a lost robot was driven again
    last_command_tick: int | None = None  # the tick of its last accepted command
    last_rejection: str = ""  # why the world last refused one of its inputs


class Change(Enum):
    """What a join or a liveliness change means for the robot in the world."""

    NONE = "none"
    REJOINS = "rejoins"  # a lost or absent robot is driven again
    GONE = "gone"  # its agent's session ended: its token is void


def pid_note(pid: int | None) -> str:
    """`` (pid N)`` for a message about an agent, or nothing when it did not say its pid."""
    return "" if pid is None else f" (pid {pid})"


class Admission:
    def __init__(self, robot_ids: tuple[str, ...], clock: Callable[[], float], new_token: Callable[[], str]):
        self.drivers = {rid: Driver() for rid in robot_ids}
        self._index = {rid: i for i, rid in enumerate(robot_ids)}
        self._clock, self._new_token = clock, new_token
        self.joined = np.zeros(len(robot_ids), dtype=bool)  # per robot: its driver holds a token
        self.alive = np.zeros(len(robot_ids), dtype=bool)  # per robot: its driver's liveliness token is up

    def admit(self, robot: str, request: Join, status: RobotStatus) -> tuple[str, bool, Change]:
        """Grant ``robot`` to the agent asking (its robot now has ``status``): its token, whether the grant is new
        (a repeated ask gets the pending one again), and what changes for the robot; ProtocolError with the reason
        for a refusal."""
        if robot not in self.drivers:
            raise ProtocolError(f"no robot {robot!r} in this run (robots: {', '.join(list(self.drivers)[:20])})")
        driver = self.drivers[robot]
        ours = bool(driver.token) and bool(request.nonce) and request.nonce == driver.nonce
        if ours and driver.alive:
            # its agent lost sight of us for a while (a cut link) but we never lost it: its grant, unchanged
            return driver.token, False, Change.NONE
        if driver.token and driver.alive:
            raise ProtocolError(f"robot {robot!r} is already driven by an agent{pid_note(driver.pid)}")
        waited = self._clock() - driver.joined_at
        pending = bool(driver.token) and waited < defaults.PENDING_JOIN_GRACE
        # the agent asked again before our reply reached it (a world slow to answer a burst of joins): the same
        # grant, not a refusal that would cost the robot its agent
        repeated = pending and ours
        if pending and not repeated:
            raise ProtocolError(
                f"robot {robot!r} has a pending join: an agent joined {waited:.1f} s ago and has not declared its "
                f"liveliness token yet (a join is void {defaults.PENDING_JOIN_GRACE:g} s after it was granted)"
            )
        if status in (RobotStatus.CAUGHT, RobotStatus.DONE):
            raise ProtocolError(f"robot {robot!r} has finished ({status})")
        if repeated:
            return driver.token, False, Change.NONE  # an absent robot rejoins when its token comes (liveliness)
        driver.token = self._new_token()
        self.joined[self._index[robot]] = bool(driver.token)
        driver.joined_at = self._clock()
        driver.pid = None if request.pid is None or request.pid is UNSET else int(request.pid)
        driver.agent = request.agent
        driver.nonce = request.nonce
        driver.joins += 1
        comes_back = status in (RobotStatus.LOST, RobotStatus.ABSENT)
        return driver.token, True, Change.REJOINS if comes_back else Change.NONE

    def liveliness(self, robot: str, present: bool, status: RobotStatus) -> Change:
        """An agent's liveliness token came or went (its robot now has ``status``)."""
        driver = self.drivers.get(robot)
        if driver is None:
            return Change.NONE
        driver.alive = present
        self.alive[self._index[robot]] = present
        if present and driver.token and status == RobotStatus.ABSENT:
            return Change.REJOINS  # granted, then marked absent by the join deadline before its agent's token came
        if not present and driver.token:
            driver.token = None  # its commands are no longer accepted; a restarted agent must join again
            self.joined[self._index[robot]] = False
            driver.lost_at.append(time.time())
            return Change.GONE
        return Change.NONE

    def holds_token(self, robot: str, token: str) -> bool:
        driver = self.drivers.get(robot)
        return driver is not None and bool(driver.token) and secrets.compare_digest(token, driver.token)

    def all_present(self) -> bool:
        """Every robot has a granted agent whose liveliness token is up."""
        return bool((self.joined & self.alive).all())

    def missing(self) -> list[str]:
        """The robots without a granted, present agent."""
        return [rid for rid, d in self.drivers.items() if not (d.token and d.alive)]

    def granted(self) -> list[str]:
        """The robots whose agent holds a token, sorted."""
        return sorted(r for r, d in self.drivers.items() if d.token)
