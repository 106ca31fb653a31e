"""The Zenoh transport: sessions set up as measured on this kind of machine (explicit endpoints, multicast
scouting off, a 1 s link lease so a hung peer is noticed in about a second) and the :class:`Transport` the loops
use. With the shells, the only code that imports zenoh."""

from __future__ import annotations

import json
import os
import socket
import time
from collections.abc import Callable
from pathlib import Path

import zenoh

from swarm import defaults
from swarm.process.credentials import Credentials
from swarm.protocol import MAX_PAYLOAD
from swarm.protocol.access import access_control, input_limits
from swarm.session.transport import Query, Sample

__all__ = [
    "SessionRefused",
    "ZenohTransport",
    "agent_config",
    "refusal",
    "ros_config",
    "router_config",
    "use_one_runtime_thread",
    "world_config",
]

# Every Zenoh runtime of the process handed over to the application runtime (one worker thread): receiving,
# sending and the network tasks share one thread, so a message does not wake a thread that wakes another.
ONE_RUNTIME_THREAD = "(rx: (handover: app), tx: (handover: app), net: (handover: app), acc: (handover: app))"


def use_one_runtime_thread() -> None:
    """Run this process's Zenoh on one thread (unless ZENOH_RUNTIME says otherwise): for a process with one link
    and a few messages a tick, an agent. Measured per agent tick (2 robots, lockstep, 1500 ticks, two pairs):
    voluntary context switches 5.4 -> 3.1, CPU outside the plan 0.30 -> 0.21-0.25 ms. Call it before the first
    session opens (Zenoh builds its runtimes then)."""
    os.environ.setdefault("ZENOH_RUNTIME", ONE_RUNTIME_THREAD)


# how a node whose link was cut retries its endpoint: every 100 ms at first, then at most every 500 ms (Zenoh's
# default, 1 s doubling to 4 s, left a healed link unused for over a second: measured in
# tests/integration/test_partitions.py)
RECONNECT = {"period_init_ms": 100, "period_max_ms": 100, "period_increase_factor": 1.0}
# ... and gives up an attempt after 1 s: one begun while the link was down waits on the kernel's SYN retries (1, 3,
# 7 s) and held a healed link unused for up to 3.6 s (Zenoh's default: 10 s); a handshake over 100 ms of lag
# takes a few hundred ms
OPEN_TIMEOUT_MS = 1000


def _config(
    mode: str, *, listen: list[str] | None = None, connect: list[str] | None = None, config_file: str | None = None
) -> zenoh.Config:
    config = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(listen))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(connect))
        # every node that connects (agents, recorders, a world behind a router) gets a lost link back soon
        config.insert_json5("connect/retry", json.dumps(RECONNECT))
        config.insert_json5("transport/unicast/open_timeout", str(OPEN_TIMEOUT_MS))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("transport/link/tx/lease", str(defaults.LEASE_MS))
    return config


def _add_tls(config: zenoh.Config, credentials: Credentials | None) -> None:
    """TLS for the session's ``tls/`` endpoints, when its credentials carry the run's TLS files: every session checks
    the server's certificate against the run's CA; a listener presents its own certificate. The certificate
    authenticates the server, the usrpwd login the client (no client certificates)."""
    tls = credentials.tls if credentials is not None else None
    if tls is None:
        return
    config.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(tls.ca)))
    if tls.certificate is not None and tls.key is not None:
        config.insert_json5("transport/link/tls/listen_certificate", json.dumps(str(tls.certificate)))
        config.insert_json5("transport/link/tls/listen_private_key", json.dumps(str(tls.key)))


def world_config(
    listen: str | None,
    config_file: str | None = None,
    connect: tuple[str, ...] = (),
    *,
    credentials: Credentials | None = None,
    dictionary: Path | None = None,
    robots: tuple[str, ...] = (),
    run_id: str,
) -> zenoh.Config:
    """The world's session: it listens; with ``credentials`` every session that connects must log in as one of
    the run's users (checked against ``dictionary``), and may then do only what its role may (swarm.protocol.access).

    ``listen=None``: behind a router (``swarm router``, given the run's credentials): the world listens nowhere, logs
    in to the router as the run's world, and leaves the checks to the router, its only link."""
    config = _config(
        "peer", listen=[listen] if listen else None, connect=list(connect) or None, config_file=config_file
    )
    config.insert_json5("downsampling", json.dumps(input_limits(run_id, robots)))
    _add_tls(config, credentials)
    # a tick's sense messages leave in one burst, and over one link when a router (or one process) carries many
    # robots: room for 16 batches of 64 KiB instead of 2, so that the burst is not dropped (puts that find the queue
    # full still are: a sense is a drop-on-congestion put, and a hung agent never holds the world up)
    config.insert_json5("transport/link/tx/queue/size/data", str(defaults.TX_QUEUE_BATCHES))
    if listen is None:
        config.insert_json5("listen/endpoints", "[]")
        if credentials is not None:
            login = {"user": credentials.user, "password": credentials.password}
            config.insert_json5("transport/auth/usrpwd", json.dumps(login))
        return config
    if credentials is not None:
        login = {"user": credentials.user, "password": credentials.password, "dictionary_file": str(dictionary)}
        config.insert_json5("transport/auth/usrpwd", json.dumps(login))
        config.insert_json5("access_control", json.dumps(access_control(credentials.run_id, robots)))
    return config


def router_config(
    listen: list[str],
    config_file: str | None = None,
    *,
    credentials: Credentials | None = None,
    dictionary: Path | None = None,
    robots: tuple[str, ...] = (),
) -> zenoh.Config:
    """A router's session (``swarm router``): it listens and forwards; with a run's ``credentials`` (the world's
    file: every user) only that run's users may connect, each may do only what its role may, as if connected to the
    world itself, and the world (behind the router) may carry the run."""
    config = _config("router", listen=listen, config_file=config_file)
    _add_tls(config, credentials)
    if credentials is not None:
        config.insert_json5("transport/auth/usrpwd", json.dumps({"dictionary_file": str(dictionary)}))
        rules = access_control(credentials.run_id, robots, on_router=True)
        config.insert_json5("access_control", json.dumps(rules))
        config.insert_json5("downsampling", json.dumps(input_limits(credentials.run_id, robots)))
    return config


REFUSALS = 3  # sessions refused in a row by a listening endpoint before we say it refused us


class SessionRefused(ConnectionError):
    """The endpoint accepts connections but refused the Zenoh session: most likely the login (the credentials are
    another run's, a stale password, or none where the run has credentials), or it is not a Zenoh endpoint."""


def _answers(connect: str, timeout: float = 0.5) -> bool:
    """Something accepts TCP connections at a ``tcp/`` or ``tls/`` endpoint (a Zenoh listener does)."""
    protocol, _, address = connect.partition("/")
    host, _, port = address.rpartition(":")
    if protocol not in ("tcp", "tls") or not port.isdigit():
        return False
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=timeout):
            return True
    except OSError:
        return False


def refusal(connect: str, credentials: Credentials | None) -> str:
    """The one line for a :class:`SessionRefused`."""
    if connect.startswith("tls/") and credentials is not None:
        ca = credentials.tls.ca if credentials.tls is not None else "no CA"
        return (
            f"{connect} refused {credentials.user}'s TLS session: its certificate is not one the run's CA ({ca}) "
            "signed for this host name (another run's CA?), or the credentials are not the run's current ones"
        )
    if credentials is None:
        return (
            f"{connect} refused a session without credentials: the run has credentials (give --credentials), "
            "or it is not a Zenoh endpoint"
        )
    return (
        f"{connect} refused {credentials.user}'s credentials: it answers, but not to them (credentials of another "
        "run or an old password? the run's credentials directory has the current ones), or it is not a Zenoh endpoint "
        "(or one that takes TLS: add --tls)"
    )


def ros_config(connect: str) -> zenoh.Config:
    """The ROS 2 side's session of a bridge: a client of the rmw_zenoh router that ROS 2 nodes use."""
    return _config("client", connect=[connect])


def agent_config(connect: str, config_file: str | None = None, credentials: Credentials | None = None) -> zenoh.Config:
    """A client session of an agent, a recorder or a probe; with ``credentials`` it logs in as their user."""
    config = _config("client", connect=[connect], config_file=config_file)
    _add_tls(config, credentials)
    if credentials is not None:
        login = {"user": credentials.user, "password": credentials.password}
        config.insert_json5("transport/auth/usrpwd", json.dumps(login))
    return config


def _bounded(data, limit: int = MAX_PAYLOAD) -> bytes | int:
    """The bytes of a received payload or attachment, or only its size when it is over the limit (an oversized
    input is refused without being copied out of Zenoh's buffer)."""
    size = len(data)
    return data.to_bytes() if size <= limit else size


class ZenohTransport:
    """One Zenoh session and everything declared on it; :meth:`close` undeclares all of it (a callback still
    declared at interpreter exit can hang the process), so every shell closes it in a ``finally``."""

    def __init__(self, session: zenoh.Session):
        self.session = session
        self._entities: list = []
        self._publishers: dict[str, zenoh.Publisher] = {}

    @classmethod
    def open(
        cls,
        config_factory: Callable[[], zenoh.Config],
        *,
        retry_for: float = 0.0,
        should_stop: Callable[[], bool] = lambda: False,
        probe: str | None = None,
    ) -> ZenohTransport:
        """Open a session; a client whose endpoint is not up yet fails at once, so retry for ``retry_for`` s.
        ``probe``: the endpoint a client connects to; when it accepts TCP connections yet refuses the session
        ``REFUSALS`` times in a row (or at the deadline, the last time), :class:`SessionRefused` rather than retrying
        until the deadline (Zenoh gives the same error for a refused login as for nobody listening)."""
        deadline = time.monotonic() + retry_for
        delay = 0.05
        refusals = 0
        while True:
            try:
                return cls(zenoh.open(config_factory()))
            except zenoh.ZError as exc:
                message = str(exc).split(" at ")[0]
                refusals = refusals + 1 if probe is not None and _answers(probe) else 0
                out_of_time = time.monotonic() >= deadline or should_stop()
                if refusals >= REFUSALS or (refusals and out_of_time):
                    raise SessionRefused(message) from None
                if out_of_time:
                    raise ConnectionError(message) from None
                time.sleep(delay)
                delay = min(delay * 2, 0.5)

    def publisher(self, key: str, *, reliable: bool = False) -> Callable[[bytes, bytes | None], None]:
        publisher = self._publishers.get(key)
        if publisher is None:
            congestion = zenoh.CongestionControl.BLOCK if reliable else zenoh.CongestionControl.DROP
            publisher = self.session.declare_publisher(
                key, encoding=zenoh.Encoding.APPLICATION_JSON, congestion_control=congestion
            )
            self._publishers[key] = publisher
            self._entities.append(publisher)
        put = publisher.put
        return lambda payload, attachment=None: put(payload, attachment=attachment)

    def send(self, key: str, payload: bytes, attachment: bytes | None, reliable: bool) -> None:
        """Put on ``key`` through a publisher kept for it (the world's ``send``: a thousand a tick in a big swarm)."""
        publisher = self._publishers.get(key)
        if publisher is None:
            self.publisher(key, reliable=reliable)
            publisher = self._publishers[key]
        if attachment is None:
            publisher.put(payload)
        else:
            publisher.put(payload, attachment=attachment)

    def subscribe(self, key_expr: str, on_sample: Callable[[Sample], None], *, limit: int = MAX_PAYLOAD) -> None:
        """Samples over ``limit`` bytes arrive as their size only."""

        def receive(sample: zenoh.Sample) -> None:
            attachment = None if sample.attachment is None else _bounded(sample.attachment, limit)
            on_sample(Sample(str(sample.key_expr), _bounded(sample.payload, limit), attachment))

        self._entities.append(self.session.declare_subscriber(key_expr, receive))

    def serve(self, key_expr: str, on_query: Callable[[Query], None]) -> None:
        def receive(query: zenoh.Query) -> None:
            key = str(query.key_expr)
            payload = None if query.payload is None else _bounded(query.payload)
            on_query(Query(key, payload, lambda data: query.reply(key, data, encoding=zenoh.Encoding.APPLICATION_JSON)))

        self._entities.append(self.session.declare_queryable(key_expr, receive))

    def get(self, key: str, payload: bytes | None, timeout: float) -> list[bytes]:
        replies = self.session.get(key, payload=payload, encoding=zenoh.Encoding.APPLICATION_JSON, timeout=timeout)
        return [r.ok.payload.to_bytes() for r in replies if r.ok]

    @property
    def closed(self) -> bool:
        return self.session.is_closed()

    def routers(self) -> int:
        """How many routers this session has a link to now."""
        return len(self.session.info.routers_zid())

    def declare_token(self, key: str):
        token = self.session.liveliness().declare_token(key)
        self._entities.append(token)
        return token

    def tokens(self, key_expr: str, timeout: float) -> list[str]:
        return [str(r.ok.key_expr) for r in self.session.liveliness().get(key_expr, timeout=timeout) if r.ok]

    def watch_tokens(self, key_expr: str, on_change: Callable[[str, bool], None]) -> None:
        def receive(sample: zenoh.Sample) -> None:
            on_change(str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT)

        self._entities.append(self.session.liveliness().declare_subscriber(key_expr, receive, history=True))

    def close(self) -> None:
        for entity in reversed(self._entities):
            try:
                entity.undeclare()
            except (zenoh.ZError, RuntimeError):  # RuntimeError: in use on another thread; the session's close ends it
                pass
        self._entities.clear()
        self.session.close()
