"""The Python front door: load a scenario, run it (in this process, or as world and agent processes over Zenoh),
bench it. ``import swarm`` re-exports these; every run returns one :class:`swarm.result.Result`.

In-process and process runs share the core: a seeded lockstep run gives the same trajectories either way.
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
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarm.core.sources import is_path as _is_path
from swarm.core.sources import load
from swarm.result import Result, log_tails

if TYPE_CHECKING:
    from swarm.core.scenario import Scenario

__all__ = ["Bench", "RunError", "bench", "load", "run", "run_processes"]


class RunError(RuntimeError):
    """A run that could not be made or did not end: the message says why (for process runs, with the end of every
    process's log)."""


def _scenario(source: Any, overrides: dict[str, Any]) -> Scenario:
    from swarm.core.overrides import apply_overrides
    from swarm.core.scenario import Scenario

    given = {k: v for k, v in overrides.items() if v is not None}
    if isinstance(source, Scenario):
        return apply_overrides(source, **given) if given else source
    return load(source, **given)


def run(
    scenario: str | Path | Scenario,
    *,
    seed: int | None = None,
    planner: str | None = None,
    robots: int | None = None,
    moving_step: float | None = None,
    max_ticks: int | None = None,
    record: str | Path | None = None,
    processes: bool = False,
    agents: Mapping[str, str | Sequence[str]] | None = None,
    timeout: float = 300.0,
    step_timeout: float = 10.0,
    join_timeout: float = 30.0,
    workdir: str | Path | None = None,
) -> Result:
    """One run of ``scenario`` (a path, TOML text or a loaded :class:`Scenario`) to its end.

    In this process by default: the world and every robot's planner stepped in lockstep, ``record`` writes a
    ``.rrd`` of it. With ``processes=True``: a world process and one agent process per robot over Zenoh on a free
    loopback port, as ``swarm run`` does (``record`` then runs the recorder process too); ``agents`` maps robot ids
    to your own agent commands (``{connect}``, ``{run_id}``, ``{robot}``, ``{credentials}`` filled in); the run
    must end within ``timeout`` seconds. Either way the seed (default: the scenario's) derives every random stream.
    """
    changes = dict(seed=seed, planner=planner, robots=robots, moving_step=moving_step, max_ticks=max_ticks)
    if processes:
        return run_processes(
            scenario, agents, **changes, record=record, timeout=timeout, step_timeout=step_timeout,
            join_timeout=join_timeout, workdir=workdir,
        )  # fmt: skip
    if agents:
        raise RunError("agents= needs processes=True (an in-process run drives every robot by its planner)")
    return _in_process(_scenario(scenario, changes), record)


def _in_process(scenario: Scenario, record: str | Path | None) -> Result:
    from swarm.core.episode import run_episode
    from swarm.core.report import collision_totals, robot_record

    recorder = None if record is None else _InProcessRecorder(str(record))
    hooks = {} if recorder is None else {"on_start": recorder.on_start, "on_tick": recorder.on_tick}
    try:
        episode = run_episode(scenario, keep_trajectories=True, **hooks)
        if recorder is not None:
            recorder.finish(episode)
    finally:
        if recorder is not None:
            recorder.close()
    report = {
        "scenario": scenario.name,
        "source": scenario.source,
        "seed": episode.seed,
        "mode": "in-process",
        "ticks": episode.ticks,
        "outcome": str(episode.outcome),
        "robots": [{"id": rid, **robot_record(stats)} for rid, stats in episode.stats.items()],
        "collisions": collision_totals(episode.stats),
        "trajectories": {rid: path.tolist() for rid, path in episode.trajectories.items()},
    }
    return Result.from_report(report)


class _InProcessRecorder:
    """The recorder of an in-process run: the same entities as ``swarm record`` makes of a process run (without
    the planners' populations and maps, which only agents attach), opened on the run's world before its first
    step."""

    def __init__(self, path: str):
        self.path = path
        self.recorder = None

    def on_start(self, world) -> None:
        from swarm.protocol import Mode
        from swarm.recording.run_recording import RunRecorder
        from swarm.session.world_messages import info_message

        info = info_message(world.scenario, world, run_id="in-process", seed=world.scenario.seed, mode=Mode.LOCKSTEP)
        self.recorder = RunRecorder(self.path, info)
        self.max_ticks = world.scenario.max_ticks
        self.on_tick(world, {})

    def on_tick(self, world, plans) -> None:
        from swarm.protocol.convert import state_from_world

        self.recorder.log_state(state_from_world(world, world.events))

    def finish(self, episode) -> None:
        from swarm.protocol import Phase, Status

        robots = sorted(episode.stats)
        status = Status(
            phase=Phase.ENDED, tick=episode.ticks, max_ticks=self.max_ticks, joined=robots, robots=robots,
            outcome=str(episode.outcome),
        )  # fmt: skip
        self.recorder.log_end(status)

    def close(self) -> None:
        if self.recorder is not None:
            self.recorder.close()


def run_processes(
    scenario: str | Path | Scenario,
    agents: Mapping[str, str | Sequence[str]] | None = None,
    *,
    seed: int | None = None,
    planner: str | None = None,
    robots: int | None = None,
    moving_step: float | None = None,
    max_ticks: int | None = None,
    record: str | Path | None = None,
    timeout: float = 300.0,
    step_timeout: float = 10.0,
    join_timeout: float = 30.0,
    workdir: str | Path | None = None,
) -> Result:
    """A run as world and agent processes over Zenoh (``swarm run`` on a free loopback port, authenticated): our
    agents for every robot, except those ``agents`` maps to a command of yours. RunError when it cannot be made
    or does not end within ``timeout`` seconds; every process it started is stopped either way."""
    from swarm.core.scenario import Scenario

    agents = dict(agents or {})
    with tempfile.TemporaryDirectory(prefix="swarm-run-") as scratch:
        folder = Path(workdir) if workdir is not None else Path(scratch)
        folder.mkdir(parents=True, exist_ok=True)
        loaded = scenario if isinstance(scenario, Scenario) else load(scenario)
        file = Path(scenario) if _is_path(scenario) else _file_of(loaded, folder)
        # the world makes every change again from the file: those the scenario was loaded with, then this run's
        changes = dict(seed=seed, planner=planner, robots=robots, moving_step=moving_step, max_ticks=max_ticks)
        given = dict(loaded.overrides) | {k: v for k, v in changes.items() if v is not None}
        robot_ids = [r.id for r in _scenario(loaded, {"robots": given.get("robots")}).robots]
        unknown = sorted(set(agents) - set(robot_ids))
        if unknown:
            raise RunError(f"{loaded.source}: no robot {', '.join(unknown)} (robots: {', '.join(robot_ids)})")
        limits = (timeout, step_timeout, join_timeout)
        return _over_zenoh(file, robot_ids, agents, given, record, limits, folder)


def _file_of(scenario: Scenario, folder: Path) -> Path:
    """The file a process run reads the scenario from: its own, or its text written into ``folder``."""
    source = Path(scenario.source)
    if source.is_file():
        return source
    if scenario.text is None:
        raise RunError("this scenario has no file or text to start the world from: load it with swarm.load")
    written = folder / "scenario.toml"
    written.write_text(scenario.text, encoding="utf-8")
    return written


def _over_zenoh(
    path: Path,
    robot_ids: list[str],
    agents: dict[str, str | Sequence[str]],
    given: dict[str, Any],
    record: str | Path | None,
    limits: tuple[float, float, float],
    folder: Path,
) -> Result:
    from swarm.process.children import stop_all
    from swarm.process.credentials import ensure_credentials, role_file, run_users
    from swarm.process.endpoints import free_port
    from swarm.process.options import ScenarioOverrides, Timing
    from swarm.protocol.access import robot_user

    timeout, step_timeout, join_timeout = limits
    run_id = f"py-{uuid.uuid4().hex[:8]}"
    connect = f"tcp/127.0.0.1:{free_port()}"
    keys = folder / "credentials"
    ensure_credentials(keys, run_id, run_users(robot_ids))
    report_path = folder / "report.json"
    command = [sys.executable, "-m", "swarm.cli", "run", str(path), "--listen", connect, "--run-id", run_id]
    command += ["--credentials", str(keys), "--report", str(report_path), "--trajectories"]
    command += Timing(step_timeout=step_timeout, join_timeout=join_timeout).to_argv()
    command += ScenarioOverrides(**given).to_argv()
    if record is not None:
        command += ["--record", str(record)]
    for robot in agents:
        command += ["--external", robot]
    logs = {"run": folder / "run.log"} | {f"agent {robot}": folder / f"agent-{robot}.log" for robot in agents}
    processes: list[tuple[str, subprocess.Popen]] = []
    timed_out = False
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
        launcher = processes[0][1]
        while launcher.poll() is None and not timed_out:
            timed_out = time.monotonic() > deadline
            time.sleep(0.05)
    finally:
        stop_all([p for _, p in processes], grace=5.0)
    if timed_out:
        seen = ""
        try:  # stopped, the world still writes what it saw
            seen = "\n".join(Result.from_report(json.loads(report_path.read_text())).explain())
        except (OSError, ValueError, KeyError):
            pass
        raise RunError(
            f"{path}: the run did not end within {timeout:g} s" + (f"\n{seen}" * bool(seen)) + f"\n{_log_tails(logs)}"
        )
    texts = {name: log.read_text(errors="replace") for name, log in logs.items() if log.exists()}
    try:
        report = json.loads(report_path.read_text())
    except (OSError, ValueError):
        raise RunError(
            f"{path}: the run wrote no report (exit code {launcher.returncode})\n{_log_tails(logs)}"
        ) from None
    return Result.from_report(report, texts)


def _start(command: list[str], log: Path) -> subprocess.Popen:
    with open(log, "w") as out:  # the child keeps its own descriptor
        try:
            return subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=out, stderr=subprocess.STDOUT)
        except OSError as exc:
            raise RunError(f"cannot start {shlex.join(command)}: {exc.strerror or exc}") from None


def _log_tails(logs: dict[str, Path]) -> str:
    return log_tails({name: log.read_text(errors="replace") for name, log in logs.items() if log.exists()})


class Bench(list):
    """A bench's runs, one row (a dict) per seed: seed, outcome, caught, steps, collisions, min clearance, path
    length and each robot's record; ``summary`` holds the totals ``swarm bench`` prints."""

    def __init__(self, rows: list[dict[str, Any]], summary: dict[str, Any]):
        super().__init__(rows)
        self.summary = summary

    def to_pandas(self):
        """The rows as a pandas DataFrame, one column per field (each robot's record left out: see the rows)."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Bench.to_pandas needs pandas (pip install pandas)") from None
        return pd.DataFrame([{k: v for k, v in row.items() if k not in ("robots", "detected")} for row in self])


def bench(
    scenario: str | Path | Scenario,
    *,
    runs: int = 10,
    seed: int | None = None,
    planner: str | None = None,
    robots: int | None = None,
    moving_step: float | None = None,
    max_ticks: int | None = None,
    jobs: int = 1,
) -> Bench:
    """``runs`` seeded in-process runs (seeds ``seed``, ``seed + 1``, …; default from the scenario's), as
    ``swarm bench`` makes them, on ``jobs`` worker processes."""
    from swarm.analysis.bench import run_bench

    loaded = _scenario(scenario, dict(planner=planner, robots=robots, moving_step=moving_step, max_ticks=max_ticks))
    summary = run_bench(loaded, runs, seed=seed, jobs=jobs)
    rows = summary.pop("per_run")
    return Bench(rows, summary)
