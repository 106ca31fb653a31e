"""``swarm.testing``: a pytest plugin for testing your own agent against a scenario (installed with the package,
loaded by pytest through its ``pytest11`` entry point).

A test asks the ``swarm_run`` fixture for a run: a world for the scenario on a free loopback port (authenticated,
as every run is by default), your agent's command for the robots you name and our SOMA agents for the others, every
process under a timeout and stopped at the end, whatever happens. It returns a :class:`RunResult`: the world's
typed report, each robot's trajectory, and assertions that say what went wrong::

    def test_my_agent_catches_the_paper_target(swarm_run):
        result = swarm_run("scenarios/paper.toml", agents={"r0": "python my_agent.py --connect {connect} "
                           "--run-id {run_id} --robot {robot} --credentials {credentials}"})
        result.assert_caught()
        result.assert_no_collision()
        result.assert_ticks(at_most=300)

The command is a string (split as a shell would, without a shell) or a list; ``{connect}``, ``{run_id}``,
``{robot}`` and ``{credentials}`` (the robot's own credentials file) are filled in. ``in_process=True`` runs the
scenario with our planners in this process instead (no network; for a planner registered in Python).
"""

from __future__ import annotations

import json
import shlex
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

__all__ = ["RobotResult", "RunResult", "SwarmRunError", "run_scenario", "swarm_run"]


class SwarmRunError(AssertionError):
    """A run that could not be made or did not end: the message says why, with the end of every process's log."""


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


@dataclass
class RunResult:
    """What a run gave: the outcome, every robot's record and trajectory, the raw report and each process's log."""

    outcome: str
    ticks: int
    robots: dict[str, RobotResult]
    trajectories: dict[str, np.ndarray]  # robot id → (ticks + 1, 2) positions
    report: dict[str, Any]
    logs: dict[str, str] = field(default_factory=dict)  # process name → its output

    def _fail(self, what: str) -> None:
        tails = "\n".join(f"--- {name} (last lines) ---\n{_tail(text)}" for name, text in self.logs.items())
        raise AssertionError(f"{what} (outcome {self.outcome} after {self.ticks} ticks)" + (f"\n{tails}" * bool(tails)))

    def assert_caught(self, *robots: str) -> RunResult:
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

    def assert_no_collision(self, *robots: str) -> RunResult:
        """No contact with an obstacle or a robot (of the given robots, or of any)."""
        for record in (self._robot(r) for r in robots) if robots else self.robots.values():
            if record.collisions_obstacle or record.collisions_robot:
                self._fail(
                    f"robot {record.id} collided: {record.collisions_obstacle} with obstacles, "
                    f"{record.collisions_robot} with robots"
                )
        return self

    def assert_clearance(self, at_least: float, *robots: str) -> RunResult:
        """Every robot (or the given ones) kept at least ``at_least`` metres from every body, all run long."""
        for record in (self._robot(r) for r in robots) if robots else self.robots.values():
            if record.min_clearance is not None and record.min_clearance < at_least:
                self._fail(f"robot {record.id} came within {record.min_clearance:.3f} m of a body (< {at_least} m)")
        return self

    def assert_ticks(self, at_most: int) -> RunResult:
        """The run ended within ``at_most`` ticks."""
        if self.ticks > at_most:
            self._fail(f"the run took {self.ticks} ticks (> {at_most})")
        return self

    def _robot(self, robot: str) -> RobotResult:
        if robot not in self.robots:
            raise AssertionError(f"no robot {robot!r} in this run (robots: {', '.join(self.robots)})")
        return self.robots[robot]


def _tail(text: str, lines: int = 15) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


def _result(report: dict[str, Any], logs: dict[str, str]) -> RunResult:
    robots = {
        r["id"]: RobotResult(
            id=r["id"],
            status=r["status"],
            caught=bool(r["caught"]),
            catch_tick=r.get("catch_tick"),
            collisions_obstacle=int(r["collisions_obstacle"]),
            collisions_robot=int(r["collisions_robot"]),
            min_clearance=r.get("min_clearance"),
            missed_ticks=int(r.get("missed_ticks", 0)),
            path_length=float(r.get("path_length", 0.0)),
        )
        for r in report["robots"]
    }
    trajectories = {rid: np.array(path, dtype=float) for rid, path in (report.get("trajectories") or {}).items()}
    return RunResult(report["outcome"], int(report["ticks"]), robots, trajectories, report, logs)


def run_scenario(
    scenario: str | Path,
    agents: Mapping[str, str | Sequence[str]] | None = None,
    *,
    planner: str | None = None,
    seed: int | None = None,
    max_ticks: int | None = None,
    timeout: float = 300.0,
    step_timeout: float = 10.0,
    join_timeout: float = 30.0,
    workdir: str | Path | None = None,
    in_process: bool = False,
) -> RunResult:
    """One run of ``scenario`` to its end (see the module's docstring); SwarmRunError when it cannot be made or
    does not end within ``timeout`` seconds (every process it started is stopped either way)."""
    from swarm.core.scenario import load_scenario

    agents = dict(agents or {})
    loaded = load_scenario(scenario)
    unknown = sorted(set(agents) - {r.id for r in loaded.robots})
    if unknown:
        raise SwarmRunError(
            f"{scenario}: no robot {', '.join(unknown)} (robots: {', '.join(r.id for r in loaded.robots)})"
        )
    if in_process:
        if agents:
            raise SwarmRunError("in_process runs use our planners: give agents=None")
        return _in_process(loaded, planner, seed, max_ticks)
    with tempfile.TemporaryDirectory(prefix="swarm-testing-") as scratch:
        folder = Path(workdir) if workdir is not None else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        limits = (timeout, step_timeout, join_timeout)
        return _over_zenoh(Path(scenario), loaded, agents, planner, seed, max_ticks, limits, folder)


def _in_process(scenario, planner: str | None, seed: int | None, max_ticks: int | None) -> RunResult:
    from swarm.core.episode import run_episode
    from swarm.core.report import robot_record

    if planner is not None:
        scenario = scenario.with_planner(planner)
    scenario = scenario.with_overrides(seed=seed, max_ticks=max_ticks)
    episode = run_episode(scenario, keep_trajectories=True)
    records = [{"id": rid, **robot_record(stats)} for rid, stats in episode.stats.items()]
    report = {
        "outcome": episode.outcome,
        "ticks": episode.ticks,
        "robots": records,
        "trajectories": {rid: path.tolist() for rid, path in episode.trajectories.items()},
    }
    return _result(report, {})


def _over_zenoh(
    path: Path,
    scenario,
    agents: dict[str, str | Sequence[str]],
    planner: str | None,
    seed: int | None,
    max_ticks: int | None,
    limits: tuple[float, float, float],
    folder: Path,
) -> RunResult:
    from swarm.process.credentials import ensure_credentials, role_file, run_users
    from swarm.process.endpoints import free_port
    from swarm.protocol.access import robot_user

    timeout, step_timeout, join_timeout = limits
    run_id = f"test-{uuid.uuid4().hex[:8]}"
    connect = f"tcp/127.0.0.1:{free_port()}"
    keys = folder / "credentials"
    ensure_credentials(keys, run_id, run_users([r.id for r in scenario.robots]))
    report_path = folder / "report.json"
    command = [sys.executable, "-m", "swarm.cli", "run", str(path), "--listen", connect, "--run-id", run_id]
    command += ["--credentials", str(keys), "--report", str(report_path), "--trajectories"]
    command += ["--step-timeout", repr(step_timeout), "--join-timeout", repr(join_timeout)]
    for flag, value in (("--planner", planner), ("--seed", seed), ("--max-ticks", max_ticks)):
        if value is not None:
            command += [flag, str(value)]
    for robot in agents:
        command += ["--external", robot]
    logs = {"run": folder / "run.log"} | {f"agent {robot}": folder / f"agent-{robot}.log" for robot in agents}
    processes: list[tuple[str, subprocess.Popen]] = []
    try:
        processes.append(("run", _start(command, logs["run"])))
        for robot, agent in agents.items():
            fields = {
                "connect": connect,
                "run_id": run_id,
                "robot": robot,
                "credentials": str(role_file(keys, robot_user(robot))),
            }
            words = shlex.split(agent) if isinstance(agent, str) else list(agent)
            processes.append((f"agent {robot}", _start([w.format(**fields) for w in words], logs[f"agent {robot}"])))
        deadline = time.monotonic() + timeout
        run = processes[0][1]
        while run.poll() is None:
            if time.monotonic() > deadline:
                raise SwarmRunError(f"{path}: the run did not end within {timeout:g} s\n{_log_tails(logs)}")
            time.sleep(0.05)
    finally:
        _stop_all(p for _, p in processes)
    texts = {name: log.read_text(errors="replace") for name, log in logs.items() if log.exists()}
    try:
        report = json.loads(report_path.read_text())
    except (OSError, ValueError):
        raise SwarmRunError(
            f"{path}: the run wrote no report (exit code {run.returncode})\n{_log_tails(logs)}"
        ) from None
    return _result(report, texts)


def _start(command: list[str], log: Path) -> subprocess.Popen:
    with open(log, "w") as out:  # the child keeps its own descriptor
        try:
            return subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT)
        except OSError as exc:
            raise SwarmRunError(f"cannot start {shlex.join(command)}: {exc.strerror or exc}") from None


def _stop_all(processes) -> None:
    """Every process gets SIGTERM, then SIGKILL after a grace: nothing a test started outlives it."""
    alive = [p for p in processes if p.poll() is None]
    for p in alive:
        p.terminate()
    deadline = time.monotonic() + 5.0
    for p in alive:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5.0)


def _log_tails(logs: dict[str, Path]) -> str:
    return "\n".join(
        f"--- {name} (last lines) ---\n{_tail(log.read_text(errors='replace'))}"
        for name, log in logs.items()
        if log.exists()
    )


@pytest.fixture
def swarm_run(tmp_path):
    """``swarm_run(scenario, agents={robot: command}, **options) -> RunResult`` (:func:`run_scenario`), its logs and
    files under the test's ``tmp_path``; every process it started is stopped when the call returns."""
    count = iter(range(1_000_000))

    def run(scenario: str | Path, agents: Mapping[str, str | Sequence[str]] | None = None, **options) -> RunResult:
        options.setdefault("workdir", tmp_path / f"run-{next(count)}")
        return run_scenario(scenario, agents, **options)

    return run
