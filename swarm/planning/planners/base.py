"""The planner interface and the registry that maps scenario names (``planner = "soma"``) to classes."""

from __future__ import annotations

import importlib
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any, ClassVar

import numpy as np

from swarm.contracts import Observation, Plan, RobotBody

__all__ = [
    "ENTRY_POINTS",
    "NoParams",
    "Planner",
    "PlannerNotFound",
    "planner_class",
    "planner_names",
    "register_planner",
]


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
ENTRY_POINTS = "swarm.planners"  # the entry-point group an installed package names its planners in


class PlannerNotFound(KeyError):
    """A planner name that names nothing: ``str()`` is one line saying why."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True)
class NoParams:
    """The parameters of a planner that declares none (``params_type`` not set)."""


def register_planner(name: str) -> Callable[[type[Planner]], type[Planner]]:
    """Register a planner class under ``name`` (a scenario's ``planner = "name"``, ``--planner name``). The same
    class registered again (its module imported twice, e.g. as a script and as a module) replaces itself."""

    def decorate(cls: type[Planner]) -> type[Planner]:
        known = _REGISTRY.get(name)
        if known is not None and not _same_class(known, cls):
            raise ValueError(
                f"planner {name!r} is registered twice ({known.__module__}.{known.__qualname__}, "
                f"{cls.__module__}.{cls.__qualname__})"
            )
        _check(cls, name)
        cls.name = name
        _REGISTRY[name] = cls
        return cls

    return decorate


def planner_class(name: str) -> type[Planner]:
    """The class of a planner: a registered name, ``package.module:Class`` (imported, and registered under that
    name), or a name an installed package declares in the ``swarm.planners`` entry-point group."""
    if name in _REGISTRY:
        return _REGISTRY[name]
    if ":" in name:
        cls = _import_planner(name)
    else:
        found = [e for e in entry_points(group=ENTRY_POINTS) if e.name == name]
        if not found:
            raise PlannerNotFound(f"unknown planner {name!r} (known: {', '.join(planner_names())}; or give "
                                  "package.module:Class)")  # fmt: skip
        cls = _import_planner(found[0].value, f"entry point {name!r} ({ENTRY_POINTS})")
    _check(cls, name)
    if cls.name == Planner.name:
        cls.name = name
    _REGISTRY[name] = cls
    return cls


def planner_names(installed: bool = True) -> list[str]:
    """The registered planners and (``installed``) those installed packages declare (plugins named
    ``module:Class`` are not listed: any importable one works)."""
    names = {name for name in _REGISTRY if ":" not in name}
    if installed:
        names |= {e.name for e in entry_points(group=ENTRY_POINTS)}
    return sorted(names)


def _import_planner(target: str, what: str | None = None) -> type[Planner]:
    what = what or f"planner {target!r}"
    module_name, _, attribute = target.partition(":")
    if not module_name or not attribute:
        raise PlannerNotFound(f"{what}: give package.module:Class")
    here = os.getcwd()
    if here not in sys.path and "" not in sys.path:  # as `python -m` would: the working directory's modules too
        sys.path.append(here)
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # the plugin's own import error, whatever it is: said in one line
        raise PlannerNotFound(f"{what}: cannot import {module_name} ({type(exc).__name__}: {exc})") from None
    cls: Any = module
    for part in attribute.split("."):
        cls = getattr(cls, part, None)
        if cls is None:
            raise PlannerNotFound(f"{what}: module {module_name} has no {attribute}")
    return cls


def _check(cls: Any, name: str) -> None:
    """A planner class, or PlannerNotFound saying why not; one that declares no parameters takes none."""
    if not (isinstance(cls, type) and issubclass(cls, Planner)):
        raise PlannerNotFound(f"planner {name!r}: {cls!r} is not a swarm.Planner subclass")
    if cls.plan is Planner.plan:
        raise PlannerNotFound(f"planner {name!r}: {cls.__qualname__} does not implement plan(observation)")
    if not hasattr(cls, "params_type"):
        cls.params_type = NoParams


def _same_class(a: type, b: type) -> bool:
    """One class defined twice by importing its module twice (as ``__main__`` and by its name, or reloaded)."""
    return a.__qualname__ == b.__qualname__ and (
        a.__module__ == b.__module__ or "__main__" in (a.__module__, b.__module__)
    )
