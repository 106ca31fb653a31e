"""An in-memory network for tests: every delivery waits in one queue until the loop that waits for it runs, and
time is virtual, so a whole run's rules play out in one thread, deterministically, without sleeping."""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from swarm.session.transport import Query, Sample

__all__ = ["MemoryInbox", "MemoryNetwork", "MemoryTransport", "key_intersects"]


def key_intersects(a: str, b: str) -> bool:
    """Whether two key expressions share a key (``*``: one chunk, ``**``: any number of chunks), as Zenoh has it."""
    return _intersects(a.split("/"), b.split("/"))


def _intersects(a: list[str], b: list[str]) -> bool:
    if not a or not b:
        return (not a or a == ["**"]) and (not b or b == ["**"])
    if a[0] == "**":
        return _intersects(a[1:], b) or _intersects(a, b[1:])
    if b[0] == "**":
        return _intersects(a, b[1:]) or _intersects(a[1:], b)
    if a[0] == "*" or b[0] == "*" or a[0] == b[0]:
        return _intersects(a[1:], b[1:])
    return False


@dataclass
class _MemoryToken:
    network: MemoryNetwork
    key: str
    alive: bool = True

    def undeclare(self) -> None:
        if self.alive:
            self.alive = False
            self.network.tokens.remove(self.key)
            self.network.notify_token(self.key, False)


@dataclass
class MemoryNetwork:
    """One process's worth of network: deliveries wait in a queue until :meth:`run_pending`, time is virtual."""

    now: float = 0.0
    pending: deque = field(default_factory=deque)
    subscribers: list[tuple[str, Callable[[Sample], None]]] = field(default_factory=list)
    queryables: list[tuple[str, Callable[[Query], None]]] = field(default_factory=list)
    watchers: list[tuple[str, Callable[[str, bool], None]]] = field(default_factory=list)
    tokens: list[str] = field(default_factory=list)
    puts: list[Sample] = field(default_factory=list)  # everything ever put, for tests to read

    def run_pending(self) -> int:
        """Deliver what is queued (deliveries may queue more); how many were delivered."""
        count = 0
        while self.pending:
            self.pending.popleft()()
            count += 1
        return count

    def put(self, key: str, payload: bytes, attachment: bytes | None = None) -> None:
        sample = Sample(key, payload, attachment)
        self.puts.append(sample)
        for pattern, callback in list(self.subscribers):
            if key_intersects(pattern, key):
                self.pending.append(lambda c=callback: c(sample))

    def query(self, key: str, payload: bytes | None, on_reply: Callable[[bytes], None]) -> None:
        for pattern, callback in list(self.queryables):
            if key_intersects(pattern, key):
                reply = lambda data, r=on_reply: self.pending.append(lambda: r(data))  # noqa: E731
                query = Query(key, payload, reply)
                self.pending.append(lambda c=callback, q=query: c(q))

    def notify_token(self, key: str, present: bool) -> None:
        for pattern, callback in list(self.watchers):
            if key_intersects(pattern, key):
                self.pending.append(lambda c=callback: c(key, present))

    def transport(self) -> MemoryTransport:
        return MemoryTransport(self)

    def inbox(self) -> MemoryInbox:
        return MemoryInbox(self)


class MemoryTransport:
    """A :class:`Transport` on a :class:`MemoryNetwork`; ``get`` is not offered (nothing may block in one thread):
    memory agents use :meth:`MemoryNetwork.query` and react to the reply."""

    def __init__(self, network: MemoryNetwork):
        self.network = network
        self._tokens: list[_MemoryToken] = []

    def publisher(self, key: str, *, reliable: bool = False) -> Callable[[bytes, bytes | None], None]:
        return lambda payload, attachment=None: self.network.put(key, payload, attachment)

    def subscribe(self, key_expr: str, on_sample: Callable[[Sample], None], *, limit: int = 0) -> None:
        self.network.subscribers.append((key_expr, on_sample))

    def serve(self, key_expr: str, on_query: Callable[[Query], None]) -> None:
        self.network.queryables.append((key_expr, on_query))

    def get(self, key: str, payload: bytes | None, timeout: float) -> list[bytes]:
        raise NotImplementedError("a memory network does not block: use MemoryNetwork.query")

    def declare_token(self, key: str) -> _MemoryToken:
        token = _MemoryToken(self.network, key)
        self.network.tokens.append(key)
        self._tokens.append(token)
        self.network.notify_token(key, True)
        return token

    def tokens(self, key_expr: str, timeout: float) -> list[str]:
        return [key for key in self.network.tokens if key_intersects(key_expr, key)]

    def watch_tokens(self, key_expr: str, on_change: Callable[[str, bool], None]) -> None:
        self.network.watchers.append((key_expr, on_change))
        for key in self.network.tokens:
            if key_intersects(key_expr, key):
                self.network.pending.append(lambda k=key: on_change(k, True))

    def close(self) -> None:
        for token in self._tokens:
            token.undeclare()


class MemoryInbox:
    """A loop's inbox on a memory network: waiting delivers what the network holds, and when nothing arrives the
    virtual clock jumps to the end of the wait."""

    def __init__(self, network: MemoryNetwork):
        self.network = network
        self._items: deque = deque()
        self.max_wait = float("inf")  # virtual seconds one empty wait may pass (tests that watch time go by)

    def clock(self) -> float:
        return self.network.now

    def put(self, item: Any) -> None:
        self._items.append(item)

    def get(self, timeout: float) -> Any | None:
        if not self._items:
            self.network.run_pending()
        if self._items:
            return self._items.popleft()
        self.network.now += min(max(timeout, 0.0), self.max_wait)
        return None
