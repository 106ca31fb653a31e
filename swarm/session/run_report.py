"""A world run's report (``--report``): outcome, every robot's record and agent, collisions, counters, timing.
Pure: built from what the world host kept."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarm.core.report import collision_totals, percentiles, robot_record
from swarm.core.simulation import World

__all__ = ["Counters", "Timing", "run_report"]


@dataclass
class Timing:
    """Per tick: its length, the wait for commands, the step and the publishing; each agent's plan time."""

    tick_s: list[float] = field(default_factory=list)
    wait_s: list[float] = field(default_factory=list)
    step_s: list[float] = field(default_factory=list)
    publish_s: list[float] = field(default_factory=list)
    plan_ms: list[float] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        total = sum(self.tick_s)
        return {
            "ticks_per_s": len(self.tick_s) / total if total > 0 else None,
            "tick_ms": percentiles(self.tick_s, 1e3),
            "wait_ms": percentiles(self.wait_s, 1e3),
            "step_ms": percentiles(self.step_s, 1e3),
            "publish_ms": percentiles(self.publish_s, 1e3),
            "agent_plan_ms": percentiles(self.plan_ms),
        }


@dataclass
class Counters:
    """What the world answered and what it dropped, over the run."""

    errors_sent: int = 0
    warnings_sent: int = 0
    unanswered: int = 0  # rejections counted but not answered one by one
    dropped_unread: int = 0  # inputs over the per-second budget, dropped by the loop before decoding


def run_report(
    world: World, drivers: dict, *, head: dict[str, Any], counters: Counters, timing: Timing,
    times: dict[str, Any], trails: list[np.ndarray] | None,
) -> dict[str, Any]:  # fmt: skip
    """``head``: the run's identity (scenario, source, run id, seed, mode) in report order; ``drivers``: robot id ->
    its driver (pid, agent, joins, when it was lost and rejoined); ``times``: start-up and wall-clock figures;
    ``trails``: every tick's robot positions, or None to leave the trajectories out."""
    robots = []
    for rid in world.robot_ids:
        d = drivers[rid]
        record = {"id": rid, "pid": d.pid, "agent": d.agent, "joins": d.joins, "lost_at": d.lost_at}
        record |= {"lost_ticks": d.lost_ticks, "rejoin_ticks": d.rejoin_ticks}
        record |= {"last_command_tick": d.last_command_tick, "last_rejection": d.last_rejection}
        robots.append(record | robot_record(world.stats[rid]))
    report = {
        **head,
        "robots": robots,
        "collisions": collision_totals(world.stats),
        "errors_sent": counters.errors_sent,
        "warnings_sent": counters.warnings_sent,
        "rejected_unanswered": counters.unanswered,
        "inputs_dropped_unread": counters.dropped_unread,
        **times,
        "timing": timing.summary(),
    }
    if trails is not None:
        stacked = np.stack(trails)
        report["trajectories"] = {rid: stacked[:, i].tolist() for i, rid in enumerate(world.robot_ids)}
    return report
