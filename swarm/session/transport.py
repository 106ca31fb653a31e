"""What the world and agent loops need of a network, and an in-memory one for tests.

The loops never name Zenoh: they publish, subscribe, answer and watch liveliness tokens through a
:class:`Transport`. ``swarm.process.zenoh_transport`` is the real one; ``swarm.session.memory`` delivers everything
in one thread, on a virtual clock, so the rules of a whole run can be tested without sockets or processes.
"""

from __future__ import annotations

import queue
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

__all__ = ["Inbox", "Query", "Sample", "ThreadInbox", "Token", "Transport"]


@dataclass(frozen=True)
class Sample:
    """A received put: its key, its payload (or, when over the size limit, only its size) and attachment."""

    key: str
    payload: bytes | int
    attachment: bytes | int | None = None


@dataclass(frozen=True)
class Query:
    key: str
    payload: bytes | int | None
    reply: Callable[[bytes], None]  # answer on the query's own key


class Token(Protocol):
    def undeclare(self) -> None: ...


class Transport(Protocol):
    """The network as the loops use it. Callbacks may run on the transport's threads: they only queue work."""

    def publisher(self, key: str, *, reliable: bool = False) -> Callable[[bytes, bytes | None], None]:
        """A function that puts on ``key``; ``reliable`` ones block under congestion instead of dropping."""

    def subscribe(self, key_expr: str, on_sample: Callable[[Sample], None], *, limit: int = ...) -> None:
        """Samples over ``limit`` bytes (default: the agents' limit) arrive as their size only."""

    def serve(self, key_expr: str, on_query: Callable[[Query], None]) -> None: ...

    def get(self, key: str, payload: bytes | None, timeout: float) -> list[bytes]:
        """Ask every queryable of ``key``; their replies within ``timeout`` seconds."""

    def declare_token(self, key: str) -> Token: ...

    def tokens(self, key_expr: str, timeout: float) -> list[str]:
        """The liveliness tokens on the network that match ``key_expr`` now."""

    def watch_tokens(self, key_expr: str, on_change: Callable[[str, bool], None]) -> None:
        """``on_change(key, present)`` for every token already there and every later change."""

    def close(self) -> None: ...


class Inbox(Protocol):
    """What arrived for a loop, in order; ``get`` waits up to ``timeout`` seconds and returns None if nothing came."""

    def put(self, item: Any) -> None: ...

    def get(self, timeout: float) -> Any | None: ...

    def clock(self) -> float: ...


class ThreadInbox:
    """For real transports: callbacks on the network's threads put, the loop's own thread gets."""

    def __init__(self) -> None:
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self.clock = time.monotonic

    def put(self, item: Any) -> None:
        self._queue.put(item)

    def get(self, timeout: float) -> Any | None:
        try:
            return self._queue.get(timeout=max(timeout, 0.0))
        except queue.Empty:
            return None
