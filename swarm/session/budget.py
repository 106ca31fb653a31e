"""Bounds on what the world spends on its input: a flood of bad messages costs it a fixed amount per second, not
one decoding and one answer per message."""

from __future__ import annotations

import threading
from collections.abc import Callable

__all__ = ["AnswerBudget", "DropCounter", "InputBudget"]


class InputBudget:
    """Inputs admitted per source (a robot id, or ``_`` for every key that names none) per second of ``clock``;
    called on the network's threads, before anything is copied or queued."""

    def __init__(self, per_second: int, clock: Callable[[], float], dropped: DropCounter):
        self.per_second, self.clock, self.dropped = per_second, clock, dropped
        self._window = clock()
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()

    def admit(self, source: str) -> bool:
        with self._lock:
            now = self.clock()
            if now - self._window >= 1.0:
                self._window, self._counts = now, {}
            count = self._counts.get(source, 0) + 1
            self._counts[source] = count
        if count <= self.per_second:
            return True
        self.dropped.add(source)
        return False


class DropCounter:
    """What the loop dropped unread, per source, until the world takes the counts."""

    def __init__(self) -> None:
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()

    def add(self, source: str) -> None:
        with self._lock:
            self._counts[source] = self._counts.get(source, 0) + 1

    def take_counts(self) -> dict[str, int]:
        with self._lock:
            counts, self._counts = self._counts, {}
        return counts


class AnswerBudget:
    """Answers per robot per second; the rest are counted, and said once a second in one answer per robot."""

    def __init__(self, per_second: int, clock: Callable[[], float]):
        self.per_second, self.clock = per_second, clock
        self._window = clock()
        self._answered: dict[str, int] = {}
        self._unanswered: dict[str, int] = {}

    def take(self, robot: str) -> bool:
        count = self._answered.get(robot, 0) + 1
        self._answered[robot] = count
        if count <= self.per_second:
            return True
        self._unanswered[robot] = self._unanswered.get(robot, 0) + 1
        return False

    def due(self, now: float) -> bool:
        return now - self._window >= 1.0

    def roll(self, dropped: dict[str, int]) -> dict[str, tuple[int, int]]:
        """Start a new second; per robot, (rejections not answered, inputs dropped unread) in the one that ended."""
        robots = set(self._unanswered) | set(dropped)
        summary = {r: (self._unanswered.get(r, 0), dropped.get(r, 0)) for r in sorted(robots)}
        self._window, self._answered, self._unanswered = self.clock(), {}, {}
        return summary
