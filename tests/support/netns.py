"""Hosts for tests: Linux network namespaces joined by veth pairs on one bridge, made by the test and removed after it.

Each host is a namespace with one address on 10.<net>.0.0/24; the bridge lives in the namespace the tests run in, so
traffic between hosts stays inside the namespaces and the bridge. A host is cut off by setting its bridge-side link
down (a partition: its packets go nowhere, no connection is reset) and healed by setting it up again.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from tests.support.procs import SWARM, with_login

__all__ = ["Hosts", "hosts", "why_no_namespaces"]


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10, check=check)


def why_no_namespaces() -> str | None:
    """Why these tests cannot run here (no root, no ``ip``, namespaces refused), or None."""
    if shutil.which("ip") is None:
        return "the ip command (iproute2) is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root"
    probe = f"swprobe{os.getpid()}"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()[:200]}"
    _ip("netns", "del", probe, check=False)
    return None


class Hosts:
    """Namespaces named ``<prefix><host>``; ``address(host)`` is its IPv4 address on the bridge."""

    def __init__(self, names: list[str], tag: str, net: int):
        self.names, self.tag, self.net = names, tag, net
        self.bridge = f"br{tag}"

    def namespace(self, host: str) -> str:
        return f"sw{self.tag}{host}"

    def address(self, host: str) -> str:
        return f"10.{self.net}.0.{self.names.index(host) + 1}"

    def _bridge_side(self, host: str) -> str:
        return f"v{self.tag}{host}"

    def up(self) -> None:
        _ip("link", "add", self.bridge, "type", "bridge")
        _ip("link", "set", self.bridge, "up")
        for host in self.names:
            ns, outer, inner = self.namespace(host), self._bridge_side(host), f"e{self.tag}{host}"
            _ip("netns", "add", ns)
            _ip("link", "add", outer, "type", "veth", "peer", "name", inner)
            _ip("link", "set", inner, "netns", ns)
            _ip("link", "set", outer, "master", self.bridge)
            _ip("link", "set", outer, "up")
            _ip("-n", ns, "addr", "add", f"{self.address(host)}/24", "dev", inner)
            _ip("-n", ns, "link", "set", inner, "up")
            _ip("-n", ns, "link", "set", "lo", "up")

    def down(self) -> None:
        for host in self.names:
            _ip("netns", "del", self.namespace(host), check=False)  # takes its end of the veth pair with it
            _ip("link", "del", self._bridge_side(host), check=False)
        _ip("link", "del", self.bridge, check=False)

    def cut(self, host: str) -> float:
        """Partition ``host`` from the others; the monotonic time it happened."""
        _ip("link", "set", self._bridge_side(host), "down")
        return time.monotonic()

    def heal(self, host: str) -> float:
        _ip("link", "set", self._bridge_side(host), "up")
        return time.monotonic()

    def spawn(self, host: str, args: list[str], log: Path) -> subprocess.Popen:
        """``swarm <args>`` on ``host`` (``ip netns exec`` execs it: the pid is the swarm process's own)."""
        return subprocess.Popen(
            ["ip", "netns", "exec", self.namespace(host), *SWARM, *with_login(args)],
            stdin=subprocess.DEVNULL,
            stdout=open(log, "w"),
            stderr=subprocess.STDOUT,
        )


@contextmanager
def hosts(*names: str) -> Iterator[Hosts]:
    """Hosts ``names`` on one bridge for the length of the block (a short tag per test process keeps runs apart)."""
    tag = f"{os.getpid() % 100000:05d}"[-4:]
    made = Hosts(list(names), tag, net=100 + os.getpid() % 100)
    made.down()  # leftovers of a killed run with the same tag
    try:
        made.up()
        yield made
    finally:
        made.down()
