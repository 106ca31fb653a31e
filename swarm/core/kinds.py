"""The names a run's facts are told in — a robot's status, an event's kind, a run's outcome — shared by the world,
the protocol and the reports (a module of its own, so that reading them costs no numpy)."""

from __future__ import annotations

from enum import StrEnum

__all__ = ["EventKind", "Outcome", "RobotStatus"]


class RobotStatus(StrEnum):
    ACTIVE = "active"  # in the run, moving
    CAUGHT = "caught"  # caught its target
    DONE = "done"  # its target was caught by a teammate
    LOST = "lost"  # its agent went away; it may rejoin
    ABSENT = "absent"  # no agent joined it before the start


class EventKind(StrEnum):
    DETECT = "detect"  # a robot senses an obstacle for the first time
    COLLISION = "collision"  # a robot's disc starts to overlap an obstacle or another robot
    CATCH = "catch"
    HOLD = "hold"  # a robot had no (usable) command for the tick and held its position
    LOST = "lost"
    ABSENT = "absent"
    REJOIN = "rejoin"


class Outcome(StrEnum):
    """How a run ended. The world decides the first three; the process running it the others."""

    CAUGHT = "caught"  # the end rule was met
    TIMEOUT = "timeout"  # max ticks reached
    INCOMPLETE = "incomplete"  # nobody left to move (finished, absent, or lost for good), end rule not met
    NO_AGENTS = "no_agents"  # nobody joined, or every robot left was lost before any robot finished
    INTERRUPTED = "interrupted"  # SIGTERM or SIGINT
    ERROR = "error"  # a fault of the world process itself
