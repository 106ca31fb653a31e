"""A swarm command on a pseudo-terminal: its stdin, stdout and stderr on the pty's slave, as on a user's terminal;
the test reads and writes the master, every read with a timeout, and the process is killed in ``close`` whatever
happened."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import termios
import time
from collections.abc import Callable

from tests.support.procs import ROOT, SWARM

__all__ = ["PtyRun"]


class PtyRun:
    def __init__(self, args: list[str]):
        self.master, self.slave = os.openpty()
        self.settings_before = termios.tcgetattr(self.slave)
        # its own session, with the pty as its controlling terminal: Ctrl-C on it reaches its foreground group
        self.process = subprocess.Popen(
            SWARM + args,
            cwd=ROOT,
            stdin=self.slave,
            stdout=self.slave,
            stderr=self.slave,
            start_new_session=True,
            preexec_fn=lambda: _take_terminal(0),
        )
        self.output = b""

    def read_for(self, seconds: float) -> bytes:
        """What arrives on the master within ``seconds`` (or until the process has exited and said all)."""
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if ready:
                try:
                    chunk = os.read(self.master, 65536)
                except OSError:  # EIO: no process holds the slave any more
                    break
                self.output += chunk
            elif self.process.poll() is not None:
                break
        return self.output

    def read_until(self, found: Callable[[bytes], bool], timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if found(self.output):
                return True
            self.read_for(0.1)
        return found(self.output)

    def text(self) -> str:
        return self.output.decode("utf-8", "replace")

    def write(self, data: bytes) -> None:
        os.write(self.master, data)

    def interrupt(self) -> None:
        """Ctrl-C as the terminal sends it: SIGINT to its foreground process group."""
        os.killpg(os.tcgetpgrp(self.master), signal.SIGINT)

    def wait(self, timeout: float) -> int:
        deadline = time.monotonic() + timeout
        while self.process.poll() is None and time.monotonic() < deadline:
            self.read_for(0.1)
        self.read_for(0.2)
        return self.process.wait(timeout=max(0.1, deadline - time.monotonic()))

    def close(self) -> None:
        if self.process.poll() is None:
            try:
                os.killpg(self.process.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        self.process.wait(timeout=10)
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass


def _take_terminal(fd: int) -> None:
    """In the child, between fork and exec: make the pty (its stdin) its controlling terminal."""
    import fcntl

    fcntl.ioctl(fd, termios.TIOCSCTTY, 0)
