"""Signals as inputs: a shell's loop learns of SIGTERM / SIGINT through its inbox instead of being killed mid-step."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Callable, Iterator

__all__ = ["stop_signals"]


@contextlib.contextmanager
def stop_signals(on_stop: Callable[[int], None]) -> Iterator[None]:
    """Within the block, SIGTERM and SIGINT call ``on_stop(signum)`` instead of killing the process."""
    previous = {s: signal.signal(s, lambda signum, _frame: on_stop(signum)) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
