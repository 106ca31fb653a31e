"""Importing a heavy module on a thread while the process does other things (connects, waits for the world): the
import costs CPU, not wall time, when the main thread is waiting."""

from __future__ import annotations

import importlib
import sys
import threading

__all__ = ["preload", "wait_for"]

_THREADS: dict[str, threading.Thread] = {}
_FAILURES: dict[str, BaseException] = {}


def _load(module: str, warm_up: str | None) -> None:
    try:
        loaded = importlib.import_module(module)
        if warm_up is not None:
            getattr(loaded, warm_up)()
    except BaseException as exc:  # kept for wait_for, which raises it where the process can say it in one line
        _FAILURES[module] = exc


def preload(module: str, warm_up: str | None = None) -> None:
    """Start importing ``module`` on a daemon thread (once), then call its function ``warm_up`` (for the work a
    library defers to its first use)."""
    if module not in _THREADS and module not in sys.modules:
        thread = threading.Thread(target=_load, args=(module, warm_up), daemon=True, name=f"import {module}")
        _THREADS[module] = thread
        thread.start()


def wait_for(module: str):
    """The module, once its import (started by :func:`preload`, or now) is done; what its import or warm-up raised
    on the thread is raised here."""
    thread = _THREADS.get(module)
    if thread is not None:
        thread.join()
    if module in _FAILURES:
        raise _FAILURES[module]
    return importlib.import_module(module)
