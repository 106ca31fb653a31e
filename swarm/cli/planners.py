"""``--planner``: the one place a planner named on the command line is resolved."""

from __future__ import annotations

from swarm.cli.common import UsageError

__all__ = ["one_planner", "resolve_planners"]


def resolve_planners(text: str | None) -> list[str]:
    """The planners ``--planner`` names (one name or a comma-separated list; none without the flag): registered
    names, ``package.module:Class`` or an installed package's entry point, each checked to import."""
    from swarm.planning.planners import PlannerNotFound, planner_class

    if text is None:
        return []
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise UsageError("--planner: give one name or a comma-separated list")
    for name in names:
        try:
            planner_class(name)
        except PlannerNotFound as exc:
            raise UsageError(f"--planner {name}: {exc}") from None
    return names


def one_planner(text: str) -> str:
    names = resolve_planners(text)
    if len(names) != 1:
        raise UsageError("--planner takes one name here")
    return names[0]
