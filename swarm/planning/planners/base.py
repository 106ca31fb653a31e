"""The planner interface and the registry that maps scenario names (``planner = "soma"``) to classes."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np

from swarm.contracts import Observation, Plan, RobotBody

__all__ = ["Planner", "planner_class", "planner_names", "register_planner"]


class Planner:
    """One robot's planner. Stateful (memory of past observations) but free of I/O and global state."""

    name: ClassVar[str] = "abstract"
    params_type: ClassVar[type]

    def __init__(self, body: RobotBody, params: Any, rng: np.random.Generator):
        self.body = body
        self.params = params
        self.rng = rng

    def plan(self, observation: Observation) -> Plan:  # pragma: no cover - interface
        raise NotImplementedError

    def map_values(self, points: np.ndarray) -> np.ndarray | None:
        """The planner's own imaginary map at absolute (..., 2) points, as of its last plan; None if it has none."""
        return None


_REGISTRY: dict[str, type[Planner]] = {}


def register_planner(name: str) -> Callable[[type[Planner]], type[Planner]]:
    def decorate(cls: type[Planner]) -> type[Planner]:
        if name in _REGISTRY:
            raise ValueError(f"planner {name!r} is registered twice ({_REGISTRY[name].__name__}, {cls.__name__})")
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorate


def planner_class(name: str) -> type[Planner]:
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"unknown planner {name!r} (known: {', '.join(sorted(_REGISTRY))})") from None


def planner_names() -> list[str]:
    return sorted(_REGISTRY)
