"""Child processes: started with ``subprocess`` in their own process group, told to receive SIGTERM when their parent
dies (``PR_SET_PDEATHSIG``), and stopped with a grace period then SIGKILL, always reaped (every wait has a timeout).
"""

from __future__ import annotations

import ctypes
import signal
import subprocess
import sys
import time
from typing import Any

__all__ = ["LINUX", "die_with_parent", "prctl", "spawn_child", "stop_all"]

PR_SET_PDEATHSIG = 1
LINUX = sys.platform.startswith("linux")


def prctl(option: int, value: Any) -> int:
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    return libc.prctl(option, value, 0, 0, 0)


def die_with_parent() -> None:
    """Ask for SIGTERM when our parent dies (``PR_SET_PDEATHSIG``). In a subprocess this runs between fork and exec:
    no Python-level state is touched."""
    try:
        prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


def spawn_child(command: list[str], **kwargs: Any) -> subprocess.Popen:
    """``stdin`` is /dev/null unless given (``None``: this process's own, e.g. a terminal to read keys from)."""
    return subprocess.Popen(
        command,
        stdin=kwargs.pop("stdin", subprocess.DEVNULL),
        start_new_session=True,  # our own signal handling decides when children stop
        preexec_fn=die_with_parent if LINUX else None,
        **kwargs,
    )


def stop_all(processes: list, grace: float) -> None:
    """SIGTERM what still runs, wait up to ``grace`` seconds, then SIGKILL; always reap."""
    for p in processes:
        if p.poll() is None:
            try:
                p.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace
    for p in processes:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for p in processes:
        if p.poll() is None:
            try:
                p.kill()
            except ProcessLookupError:
                pass
            p.wait(timeout=5)
