"""Zenoh endpoints given on the command line, checked before anything starts, and local ports: a free one, whether
one listens (no Zenoh import needed)."""

from __future__ import annotations

import re
import socket
from pathlib import Path

__all__ = ["EndpointError", "accepts_connections", "check_endpoint", "free_port", "listening"]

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


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def accepts_connections(port: int, timeout: float = 0.2) -> bool:
    """Whether a TCP connection to ``port`` on loopback is accepted within ``timeout`` seconds."""
    try:
        socket.create_connection(("127.0.0.1", port), timeout).close()
        return True
    except OSError:
        return False


def listening(endpoint: str) -> bool | None:
    """Whether something listens on a ``tcp/HOST:PORT`` endpoint of this machine (read from /proc, no connection
    made); None when that cannot be told."""
    if not endpoint.startswith("tcp/"):
        return None
    try:
        port = int(endpoint.rsplit(":", 1)[1])
    except ValueError:
        return None
    found = False
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        found = True
        for line in lines:
            fields = line.split()
            if len(fields) > 3 and fields[3] == "0A" and int(fields[1].rsplit(":", 1)[1], 16) == port:
                return True
    return False if found else None
