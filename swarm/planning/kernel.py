"""The compiled SOMA kernel (:mod:`swarm.planning.soma_kernel`), loaded by the first plan that needs it: numba's
import and the kernel's load are not paid by every reader of the planners."""

from __future__ import annotations

__all__ = ["compiled_kernel"]

_kernel = None


def compiled_kernel():
    """:mod:`swarm.planning.soma_kernel`, imported by the first plan (numba: not by every reader of the planners),
    without an import statement's cost on every plan."""
    global _kernel
    if _kernel is None:
        from swarm.planning import soma_kernel

        _kernel = soma_kernel
    return _kernel
