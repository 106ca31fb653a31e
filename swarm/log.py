"""Log lines on stderr, each written in one call.

The processes of a run share the launcher's stderr. When stderr is not a terminal Python writes through at once,
so ``print`` puts a line's text and its newline in two writes, and two processes' lines could interleave mid-line
(seen with 100 agents). One write of a line shorter than the pipe's atomic size (4 KiB) is never split.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

__all__ = ["line_logger", "say"]


def say(line: str) -> None:
    """Write ``line`` and its newline to stderr in one call."""
    sys.stderr.write(line + "\n")
    sys.stderr.flush()


def line_logger(prefix: str) -> Callable[[str], None]:
    """A logger writing ``[prefix] text`` lines (e.g. ``[world]``, ``[agent r0]``)."""
    return lambda text: say(f"[{prefix}] {text}")
