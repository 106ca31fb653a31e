"""What a run gave, one type whoever ran it: ``swarm.run`` in-process or with processes, and the pytest plugin.

A :class:`Result` holds the outcome, every robot's record and trajectory, the run's report (the world's report
over Zenoh; the same fields in-process) and, for process runs, each process's log. Its ``assert_*`` methods say
what went wrong, with the logs' last lines, so a test reads as what it checks.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Result", "RobotResult", "log_tails"]


@dataclass(frozen=True)
class RobotResult:
    id: str
    status: str  # active, caught, done, lost, absent
    caught: bool
    catch_tick: int | None
    collisions_obstacle: int
    collisions_robot: int
    min_clearance: float | None  # metres, surface to surface, over the run; None: nothing was ever near
    missed_ticks: int
    path_length: float
    steps: int = 0  # ticks in which the robot was in the run

    @classmethod
    def from_record(cls, record: dict[str, Any]) -> RobotResult:
        """From a robot's entry in a report (``swarm.core.report.robot_record`` plus its id)."""
        return cls(
            id=record["id"],
            status=record["status"],
            caught=bool(record["caught"]),
            catch_tick=record.get("catch_tick"),
            collisions_obstacle=int(record["collisions_obstacle"]),
            collisions_robot=int(record["collisions_robot"]),
            min_clearance=record.get("min_clearance"),
            missed_ticks=int(record.get("missed_ticks", 0)),
            path_length=float(record.get("path_length", 0.0)),
            steps=int(record.get("steps", 0)),
        )


@dataclass
class Result:
    """What a run gave: the outcome, every robot's record and trajectory, the raw report and each process's log."""

    outcome: str  # caught, timeout, incomplete, no_agents, error
    ticks: int
    seed: int
    robots: dict[str, RobotResult]
    trajectories: dict[str, np.ndarray]  # robot id → (ticks + 1, 2) positions
    report: dict[str, Any]
    logs: dict[str, str] = field(default_factory=dict)  # process name → its output (process runs)

    @classmethod
    def from_report(cls, report: dict[str, Any], logs: dict[str, str] | None = None) -> Result:
        robots = {r["id"]: RobotResult.from_record(r) for r in report["robots"]}
        paths = report.get("trajectories") or {}
        trajectories = {rid: np.asarray(path, dtype=float).reshape(-1, 2) for rid, path in paths.items()}
        return cls(
            outcome=str(report["outcome"]),
            ticks=int(report["ticks"]),
            seed=int(report["seed"]),
            robots=robots,
            trajectories=trajectories,
            report=report,
            logs=dict(logs or {}),
        )

    @property
    def caught(self) -> bool:
        """Every target caught (the scenario's end rule met)."""
        return self.outcome == "caught"

    @property
    def collisions(self) -> dict[str, int]:
        """Contacts of the run: with obstacles, and between robots (a pair's contact counted once)."""
        obstacle = sum(r.collisions_obstacle for r in self.robots.values())
        return {"obstacle": obstacle, "robot": sum(r.collisions_robot for r in self.robots.values()) // 2}

    @property
    def min_clearance(self) -> float | None:
        """The smallest surface-to-surface distance any robot came to any body (None: nothing was ever near)."""
        values = [r.min_clearance for r in self.robots.values() if r.min_clearance is not None]
        return min(values) if values else None

    def __repr__(self) -> str:
        clearance = "-" if self.min_clearance is None else f"{self.min_clearance:.3f} m"
        return (
            f"<Result {self.outcome} after {self.ticks} ticks, seed {self.seed}, {len(self.robots)} robot(s), "
            f"collisions {self.collisions}, min clearance {clearance}>"
        )

    def explain(self) -> list[str]:
        """What the world saw of every robot that did not finish, one line each: its status, the tick of its last
        accepted command (or that it never sent one), why the world last refused its input, when its agent went;
        and, for a run that ended while a tick was open, which robots the world was waiting for."""
        lines = []
        for record in self.report["robots"]:
            if record["status"] in ("caught", "done"):
                continue
            parts = [f"{record['id']}: {record['status']}"]
            last = record.get("last_command_tick")
            if "last_command_tick" in record:
                parts.append("never sent a command" if last is None else f"last command at tick {last}")
            if record.get("last_rejection"):
                parts.append(f"rejected: {record['last_rejection']}")
            if record.get("lost_at"):
                ticks = ", ".join(map(str, record.get("lost_ticks", [])))
                parts.append(
                    f"its agent went away {len(record['lost_at'])} time(s)" + (f" (at tick {ticks})" if ticks else "")
                )
            if record.get("missed_ticks"):
                parts.append(f"{record['missed_ticks']} tick(s) without a command")
            lines.append("; ".join(parts))
        if self.report.get("waiting_for"):
            lines.append(f"the world was waiting for: {', '.join(self.report['waiting_for'])}")
        return lines

    def _fail(self, what: str) -> None:
        seen = "\n".join(self.explain())
        tails = log_tails(self.logs)
        raise AssertionError(
            f"{what} (outcome {self.outcome} after {self.ticks} ticks)" + (f"\n{seen}" * bool(seen))
            + (f"\n{tails}" * bool(tails))
        )  # fmt: skip

    def assert_caught(self, *robots: str) -> Result:
        """The run ended with every target caught (with robot ids: those robots caught theirs, or a teammate did)."""
        if not robots:
            if self.outcome != "caught":
                self._fail("the run did not end with every target caught")
            return self
        for robot in robots:
            record = self._robot(robot)
            if record.status not in ("caught", "done"):
                self._fail(f"robot {robot} did not finish: {record.status}")
        return self

    def assert_no_collision(self, *robots: str) -> Result:
        """No contact with an obstacle or a robot (of the given robots, or of any)."""
        for record in (self._robot(r) for r in robots) if robots else self.robots.values():
            if record.collisions_obstacle or record.collisions_robot:
                self._fail(
                    f"robot {record.id} collided: {record.collisions_obstacle} with obstacles, "
                    f"{record.collisions_robot} with robots"
                )
        return self

    def assert_clearance(self, at_least: float, *robots: str) -> Result:
        """Every robot (or the given ones) kept at least ``at_least`` metres from every body, all run long."""
        for record in (self._robot(r) for r in robots) if robots else self.robots.values():
            if record.min_clearance is not None and record.min_clearance < at_least:
                self._fail(f"robot {record.id} came within {record.min_clearance:.3f} m of a body (< {at_least} m)")
        return self

    def assert_ticks(self, at_most: int) -> Result:
        """The run ended within ``at_most`` ticks."""
        if self.ticks > at_most:
            self._fail(f"the run took {self.ticks} ticks (> {at_most})")
        return self

    def _robot(self, robot: str) -> RobotResult:
        if robot not in self.robots:
            raise AssertionError(f"no robot {robot!r} in this run (robots: {', '.join(self.robots)})")
        return self.robots[robot]


def log_tails(logs: dict[str, str], lines: int = 15) -> str:
    """The last ``lines`` lines of each process's log, under its name."""
    return "\n".join(
        f"--- {name} (last lines) ---\n" + "\n".join(text.strip().splitlines()[-lines:]) for name, text in logs.items()
    )
