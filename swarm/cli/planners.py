"""``--planner``: the one place a planner named on the command line is resolved."""

from __future__ import annotations

from swarm.cli.common import UsageError

__all__ = ["one_planner", "resolve_planners"]


def resolve_planners(text: str | None) -> list[str]:
    """The planners ``--planner`` names (one name or a comma-separated list; none without the flag), each checked to
    be known."""
    from swarm.planning.planners import planner_names

    if text is None:
        return []
    names = [n.strip() for n in text.split(",") if n.strip()]
    known = planner_names()
    for name in names:
        if name not in known:
            raise UsageError(f"--planner {name}: unknown planner (known: {', '.join(known)})")
    if not names:
        raise UsageError("--planner: give one name or a comma-separated list")
    return names


def one_planner(text: str) -> str:
    names = resolve_planners(text)
    if len(names) != 1:
        raise UsageError("--planner takes one name here")
    return names[0]
