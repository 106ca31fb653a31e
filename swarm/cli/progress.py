"""A progress bar with the time left: tqdm's on a terminal when tqdm is installed (the ``progress`` extra), else a
plain line — rewritten in place on a terminal, one every 10 % on a pipe or a file."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["eta_progress", "plain_progress"]


def eta_progress(label: str = "runs", stream: TextIO | None = None) -> Callable[[int, int], None]:
    """A ``progress(done, total)`` callback."""
    stream = sys.stderr if stream is None else stream
    if stream.isatty():
        try:
            from tqdm import tqdm
        except ImportError:
            pass
        else:
            return _tqdm_progress(tqdm, label, stream)
    return plain_progress(label, stream)


def _tqdm_progress(tqdm, label: str, stream: TextIO) -> Callable[[int, int], None]:
    bar = None

    def show(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = tqdm(total=total, unit=label.split()[0], desc=label, file=stream, dynamic_ncols=True)
        bar.update(done - bar.n)
        if done == total:
            bar.close()

    return show


def plain_progress(label: str = "runs", stream: TextIO | None = None) -> Callable[[int, int], None]:
    """``12/40 runs, 3.1 runs/s, 9 s left``: in place on a terminal, else a line every 10 %."""
    stream = sys.stderr if stream is None else stream
    interactive = stream.isatty()
    started = time.monotonic()
    last = [-1]

    def show(done: int, total: int) -> None:
        decile = 10 * done // total
        if not interactive and decile == last[0]:
            return
        last[0] = decile
        elapsed = time.monotonic() - started
        rate = done / elapsed if elapsed > 0 else 0.0
        left = f"{_duration((total - done) / rate)} left" if rate > 0 and done < total else f"{_duration(elapsed)}"
        line = f"{done}/{total} {label}, {rate:.1f}/s, {left}"
        stream.write(f"\r{line}\033[K" if interactive else f"{line}\n")
        if interactive and done == total:
            stream.write("\n")
        stream.flush()

    return show


def _duration(seconds: float) -> str:
    seconds = round(seconds)
    return (
        f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"
        if seconds >= 3600
        else (f"{seconds // 60}:{seconds % 60:02d}" if seconds >= 60 else f"{seconds} s")
    )
