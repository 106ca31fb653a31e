"""An in-test Zenoh client that records every message of a run (for protocol checks). Always closed."""

from __future__ import annotations

import json
import threading
import time

from swarm.process.zenoh_transport import ZenohTransport, agent_config
from swarm.protocol import Join, encode


def _allowed(user: str) -> tuple[str, ...]:
    """The keys a role may receive (swarm.protocol.access): what a logged-in Tap subscribes to."""
    if user.startswith("robot-"):
        robot = user[len("robot-") :]
        return (f"sense/{robot}", f"errors/{robot}", "status")
    return {"viewer": ("state", "status"), "recorder": ("state", "status", "errors/*", "debug/*")}[user]


class Tap:
    """A test's own client: insecure (it sees everything of an insecure run), or logged in as ``user`` of the run's
    credentials (it sees what that role may)."""

    def __init__(self, endpoint: str, run_id: str, user: str | None = None):
        self.endpoint, self.prefix, self.run_id, self.user = endpoint, f"swarm/{run_id}", run_id, user
        self.messages: list[tuple[str, bytes]] = []
        self._seen: list[tuple[str, dict | None]] = []  # self.messages decoded so far, in order (None: not an object)
        self.attachments: list[tuple[str, bytes, bytes]] = []  # (key, payload, attachment) of the samples that had one
        self.encodings: set[str] = set()  # the Zenoh encodings the samples came with
        self._lock = threading.Lock()
        self.session = None

    def __enter__(self) -> Tap:
        login = None
        if self.user is not None:
            from swarm.process.credentials import load_credentials
            from tests.support.procs import credentials_of

            login = load_credentials(credentials_of(self.run_id, self.user), run_id=self.run_id, user=self.user)
        self.transport = ZenohTransport.open(lambda: agent_config(self.endpoint, None, login), retry_for=30)
        self.session = self.transport.session
        keys = ("**",) if self.user is None else _allowed(self.user)
        # kept: dropping a subscriber undeclares it
        self._subscribers = [self.session.declare_subscriber(f"{self.prefix}/{key}", self._on) for key in keys]
        return self

    def _on(self, sample) -> None:
        key, payload, attachment = str(sample.key_expr), sample.payload.to_bytes(), sample.attachment
        with self._lock:
            self.messages.append((key, payload))
            self.encodings.add(str(sample.encoding))
            if attachment is not None:
                self.attachments.append((key, payload, attachment.to_bytes()))

    def get(self, key: str, payload: bytes | None = None, timeout: float = 2.0) -> list[bytes]:
        return [reply.payload.to_bytes() for reply in self.replies(key, payload, timeout)]

    def replies(self, key: str, payload: bytes | None = None, timeout: float = 2.0) -> list:
        """The Zenoh samples of the replies to a query (payload, encoding, ...)."""
        return [r.ok for r in self.session.get(f"{self.prefix}/{key}", payload=payload, timeout=timeout) if r.ok]

    def ask(self, key: str, payload: bytes | None = None, patience: float = 30.0) -> dict:
        """The first reply to a query, asked again until one comes (the world may still be starting)."""
        deadline = time.monotonic() + patience
        while time.monotonic() < deadline:
            replies = self.get(key, payload)
            if replies:
                return json.loads(replies[0])
            time.sleep(0.1)
        raise AssertionError(f"no reply on {self.prefix}/{key} within {patience:g} s")

    def join(self, robot: str, agent: str = "test") -> dict:
        """Join as ``robot``, like an agent; returns the join_ok message."""
        welcome = self.ask(f"join/{robot}", encode(Join(robot=robot, pid=1, agent=agent)))
        assert welcome["type"] == "join_ok", welcome
        return welcome

    def put(self, key: str, payload: bytes) -> None:
        self.session.put(f"{self.prefix}/{key}", payload)

    def declare_token(self, key: str):
        return self.session.liveliness().declare_token(f"{self.prefix}/{key}")

    def decoded(self, kind: str | None = None) -> list[tuple[str, dict]]:
        """Every message so far that is a JSON object (of type ``kind``), decoded once each: a test that polls this
        every few milliseconds through a whole run would otherwise decode the run's history again and again."""
        with self._lock:
            fresh = self.messages[len(self._seen) :]
        for key, payload in fresh:
            try:
                message = json.loads(payload.decode("utf-8"))
            except (ValueError, RecursionError):  # our own hostile puts
                message = None
            self._seen.append((key, message if isinstance(message, dict) else None))
        return [(k, m) for k, m in self._seen if m is not None and (kind is None or m.get("type") == kind)]

    def newest_sense(self, robot: str) -> dict | None:
        """The newest sense message for ``robot`` so far, if any."""
        senses = [m for k, m in self.decoded("sense") if k.endswith(f"/sense/{robot}")]
        return senses[-1] if senses else None

    def __exit__(self, *exc) -> None:
        if self.session is not None:
            self.session.close()
