"""Zenoh endpoints given on the command line, checked before anything starts (no Zenoh import needed)."""

from __future__ import annotations

import re

__all__ = ["EndpointError", "check_endpoint"]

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
