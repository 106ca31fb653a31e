"""Zenoh session set-up shared by the world and the agents (the only module besides the shells that imports zenoh).

Defaults chosen from measurements on this kind of machine (see ../shared/notes/zenoh-rerun.md): explicit
endpoints, multicast scouting off, and a 1 s link lease so a hung peer is noticed in about a second.
"""

from __future__ import annotations

import contextlib
import json
import re
import signal
import time

__all__ = [
    "DEFAULT_ENDPOINT",
    "EndpointError",
    "agent_config",
    "check_endpoint",
    "close_session",
    "open_session",
    "stop_signals",
    "world_config",
]

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
LEASE_MS = 1000
_ENDPOINT = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/[^\s]+$")


class EndpointError(ValueError):
    pass


def check_endpoint(endpoint: str) -> str:
    if not isinstance(endpoint, str) or not _ENDPOINT.match(endpoint):
        raise EndpointError(f"endpoint {endpoint!r} is not of the form tcp/HOST:PORT")
    if endpoint.startswith(("tcp/", "udp/")):
        host_port = endpoint.split("/", 1)[1]
        host, _, port = host_port.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise EndpointError(f"endpoint {endpoint!r}: expected HOST:PORT with a port in 1..65535")
    return endpoint


def _config(
    mode: str, *, listen: list[str] | None = None, connect: list[str] | None = None, config_file: str | None = None
):
    import zenoh

    config = zenoh.Config.from_file(config_file) if config_file else zenoh.Config()
    config.insert_json5("mode", json.dumps(mode))
    if listen:
        config.insert_json5("listen/endpoints", json.dumps(listen))
    if connect:
        config.insert_json5("connect/endpoints", json.dumps(connect))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("transport/link/tx/lease", str(LEASE_MS))
    return config


def world_config(listen: str, config_file: str | None = None, connect: tuple[str, ...] = ()):
    return _config("peer", listen=[listen], connect=list(connect) or None, config_file=config_file)


def agent_config(connect: str, config_file: str | None = None):
    return _config("client", connect=[connect], config_file=config_file)


def open_session(config_factory, *, retry_for: float = 0.0, should_stop=lambda: False):
    """Open a session; a client whose endpoint is not up yet fails at once, so retry for ``retry_for`` seconds."""
    import zenoh

    deadline = time.monotonic() + retry_for
    delay = 0.05
    while True:
        try:
            return zenoh.open(config_factory())
        except zenoh.ZError as exc:
            if time.monotonic() >= deadline or should_stop():
                raise ConnectionError(str(exc).split(" at ")[0]) from None
            time.sleep(delay)
            delay = min(delay * 2, 0.5)


def close_session(session, entities) -> None:
    """Undeclare ``entities`` (newest first), then close ``session``: a callback still declared at interpreter
    exit can hang the process, so every shell ends through here, in a ``finally``."""
    import zenoh

    for entity in reversed(entities):
        try:
            entity.undeclare()
        except zenoh.ZError:
            pass
    if session is not None:
        session.close()


@contextlib.contextmanager
def stop_signals(on_stop):
    """Within the block, SIGTERM and SIGINT call ``on_stop(signum)`` instead of killing the process."""
    previous = {s: signal.signal(s, lambda signum, _frame: on_stop(signum)) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
