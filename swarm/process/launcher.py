"""``swarm run``: start the world and one agent process per robot, wait for the end, leave nothing behind.

The launcher spawns, watches and stops processes; it imports zenoh only on a terminal, for its progress line
(swarm.process.live_progress), once every child is started and nothing is forked any more. The world and the
recorder are started with ``subprocess``; the agents are forked from the agent template (``swarm template``,
swarm.agents.template), a child that has imported numpy and the planners but never Zenoh, so each agent starts
with them loaded and shares their pages. With ``--teleop`` one robot's agent is ``swarm teleop``, started with
this terminal as its standard input. Every child runs in its own process group and is told to receive SIGTERM if the
launcher itself dies (``PR_SET_PDEATHSIG``); the launcher is a child subreaper while the template forks, so forked
agents are its own children (it reaps them and reads their exit codes) and not even a SIGKILLed launcher leaves
orphans running.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarm import defaults
from swarm.ids import chosen
from swarm.log import say
from swarm.process.children import spawn_child, stop_all
from swarm.process.credentials import ensure_credentials, role_file, run_users
from swarm.process.endpoints import free_port, listening
from swarm.process.live_progress import LiveLine, Tally
from swarm.process.options import RunOptions, ScenarioFacts
from swarm.process.template_client import AgentTemplate, ForkedChild, start_agents
from swarm.protocol.access import RECORDER, VIEWER, robot_user

__all__ = ["Run", "format_report", "launch"]


class Run:
    """The processes of one run — the world, the recorder if asked, one agent per robot (forked from the agent
    template, or plain subprocesses with ``agent_start="spawn"``) — started by :meth:`start` and all stopped and
    reaped when the ``with`` block ends. ``swarm run`` (``launch``) and ``swarm perf tick`` both run through here."""

    def __init__(self, options: RunOptions, scenario: ScenarioFacts):
        self.options, self.scenario = options, scenario
        # the robots whose imaginary maps the recording keeps (ValueError for an id the scenario lacks)
        self.mapped = set(chosen(list(scenario.robot_ids), options.maps, defaults.MAPS_RECORDED))
        self.endpoint = options.listen or f"tcp/127.0.0.1:{free_port()}"
        self.run_id = options.run_id or f"run-{secrets.token_hex(4)}"
        self.python = [sys.executable, "-m", "swarm.cli"]
        self.private = tempfile.mkdtemp(prefix="swarm-run-")  # 0700: the report (unless asked for), credentials
        self.report_path = options.report or os.path.join(self.private, "report.json")
        self.world: subprocess.Popen | None = None
        self.recorder: subprocess.Popen | None = None
        self.agents: dict[str, subprocess.Popen | ForkedChild] = {}
        self.processes: list = []
        self.launched_epoch: float | None = None
        self.teleop: subprocess.Popen | None = None  # the keyboard's agent, on this terminal (``--teleop``)
        self.live: LiveLine | None = None  # the updating line on a terminal (``show_progress``)
        self._viewer_login: Path | None = None

    def show_progress(self, stream) -> None:
        """Keep one updating line of the run's progress on ``stream`` (a terminal) from the start on; the world's
        log lines are passed through above it when they go to a terminal too."""
        facts = self.scenario
        self.live = LiveLine(stream, Tally(max_ticks=facts.max_ticks, robots=len(facts.robot_ids)))

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            if self.live is not None:
                self.live.close()
            stop_all(self.processes, grace=2.0)
        finally:
            shutil.rmtree(self.private, ignore_errors=True)

    def _logins(self) -> tuple[list[str], list[str], dict[str, list[str]]]:
        o = self.options
        if o.insecure:
            return ["--insecure"], ["--insecure"], {robot: ["--insecure"] for robot in self.scenario.robot_ids}
        credentials = o.credentials or os.path.join(self.private, "credentials")
        ensure_credentials(credentials, self.run_id, run_users(list(self.scenario.robot_ids)))
        self._viewer_login = role_file(credentials, VIEWER)
        agents = {r: ["--credentials", str(role_file(credentials, robot_user(r)))] for r in self.scenario.robot_ids}
        return ["--credentials", credentials], ["--credentials", str(role_file(credentials, RECORDER))], agents

    def _world_command(self, login: list[str]) -> list[str]:
        o = self.options
        command = self.python + ["world", o.scenario, "--listen", self.endpoint, "--run-id", self.run_id]
        command += o.to_argv() + ["--report", self.report_path, *login]
        if o.record:
            command.append("--wait-for-recorder")
        return command + list(o.extra_world_args)

    def _recorder_command(self, login: list[str]) -> list[str]:
        o = self.options
        return (
            self.python
            + [
                "record",
                "--connect",
                self.endpoint,
                "--run-id",
                self.run_id,
                "--out",
                o.record,
                "--join-timeout",
                repr(o.timing.join_timeout),
                "--world-grace",
                repr(defaults.LOCAL_WORLD_GRACE),
            ]
            + login
            + (["--viewer"] if o.viewer else [])
            + (["--maps", o.maps] if o.maps else [])
        )

    def _agent_argv(self, robot: str, login: list[str], verb: str = "agent") -> list[str]:
        o = self.options
        # only the robots whose maps are recorded compute and send them
        map_every = o.map_every if robot in self.mapped else 0
        debug = ["--debug", "--map-every", str(map_every)] if o.record else []
        argv = [verb, "--connect", self.endpoint, "--run-id", self.run_id, "--robot", robot]
        # on the world's machine, over loopback: a world gone is a world dead, no link to wait for
        timing = ["--join-timeout", repr(o.timing.join_timeout), "--world-grace", repr(defaults.LOCAL_WORLD_GRACE)]
        return argv + timing + login + debug + list(o.extra_agent_args)

    def start(self) -> None:
        """Start every process of the run (the agents of robots that are not ``external``)."""
        o = self.options
        world_login, recorder_login, agent_login = self._logins()
        self.launched_epoch = time.time()
        ours = [r for r in self.scenario.robot_ids if r not in o.external and r != o.teleop]
        # every child's log lines go through us when a progress line shares their terminal (LiveLine.pass_through)
        logs, log_pipe = os.pipe() if self.live is not None and sys.stderr.isatty() else (None, None)
        template = None
        if ours and o.agent_start == "fork":
            try:  # first, so that its imports run while the world starts
                template = AgentTemplate(self.python, stderr=log_pipe)
                self.processes.append(template.process)
            except OSError as exc:
                say(f"[run] cannot fork agents from a template ({exc}): starting each on its own")
        try:
            self.world = spawn_child(self._world_command(world_login), stderr=log_pipe)
            self.processes.insert(0, self.world)
            if o.record:
                self.recorder = spawn_child(self._recorder_command(recorder_login), stderr=log_pipe)
                self.processes.append(self.recorder)
            if ours or o.teleop:
                self._wait_untillistening(o.timing.join_timeout)
            argvs = {robot: self._agent_argv(robot, agent_login[robot]) for robot in ours}
            start_agents(template, self.python, argvs, self._started_agent, tag="run", stderr=log_pipe)
            if o.teleop:  # on this terminal: its keys, its status line (a child of ours: stopped with the rest)
                argv = self._agent_argv(o.teleop, agent_login[o.teleop], verb="teleop")
                self.teleop = self.agents[o.teleop] = spawn_child(self.python + argv, stdin=None)
                self.processes.append(self.teleop)
        finally:
            if template is not None:
                template.close()
                self.processes.remove(template.process)  # reaped
            if log_pipe is not None:  # the children hold it now: the pipe ends when the last of them does
                os.close(log_pipe)
                self.live.pass_through(os.fdopen(logs, "rb"), sys.stderr)
        if self.live is not None:  # no fork after this point: the spectator's session may open here
            self.live.open(self.endpoint, self.run_id, self._viewer_login)
        if o.external:
            logins = "; ".join(f"{r}: {' '.join(agent_login[r])}" for r in o.external)
            say(
                f"[run] waiting up to {o.timing.join_timeout:g} s for external agents of {', '.join(o.external)}: "
                f"--connect {self.endpoint} --run-id {self.run_id} ({logins})"
            )

    def _started_agent(self, robot: str, process) -> None:
        self.agents[robot] = process
        self.processes.append(process)

    def _wait_untillistening(self, timeout: float) -> None:
        """Agents started before the world listens only retry their connection: wait (at most ``timeout`` s, and no
        longer than the world lives) until it does, when that can be told."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.world.poll() is None:
            if listening(self.endpoint) is not False:
                return
            time.sleep(0.02)

    def budget_s(self) -> float:
        """How long the world may take, at most, before it is stopped."""
        t = self.options.timing
        per_tick = t.step_timeout if t.mode == "lockstep" else t.tick_period
        rejoin = t.join_timeout if t.rejoin_timeout is None else t.rejoin_timeout
        return t.join_timeout * 2 + rejoin + self.scenario.max_ticks * (per_tick + 0.05) + 60

    def wait_for_world(
        self, stop_asked: Callable[[], bool], on_poll: Callable[[], None] | None = None, budget: float | None = None
    ) -> bool:
        """Wait until the world exits, ``stop_asked()``, or its budget is spent (then it is stopped); whether it
        ended on its own."""
        budget = self.budget_s() if budget is None else budget
        deadline = time.monotonic() + budget
        while self.world.poll() is None and not stop_asked():
            if time.monotonic() > deadline:
                say(f"[run] the world did not finish within {budget:.0f} s; stopping it")
                break
            if on_poll is not None:
                on_poll()
            try:  # the end is seen at once
                self.world.wait(timeout=0.05)
            except subprocess.TimeoutExpired:
                pass
        if self.live is not None:
            self.live.close()
        ended = self.world.poll() is not None
        if not ended and not stop_asked():
            stop_all([self.world], grace=5.0)
        return ended

    def wait_for_the_rest(self) -> None:
        """After the world: agents leave on their own once it said the run ended (a moment); the recorder may need
        longer to write out the end of its file. Then whatever is left is stopped."""
        end = time.monotonic() + 3.0
        for p in self.processes:
            if p is self.world:
                continue
            try:
                p.wait(timeout=max(0.0, (end + (27.0 if p is self.recorder else 0.0)) - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        stop_all(self.processes, grace=2.0)

    def report(self) -> dict[str, Any] | None:
        return _read(self.report_path)


def launch(options: RunOptions, scenario: ScenarioFacts) -> int:
    interrupted: dict[str, int] = {}

    def on_signal(signum, _frame):
        interrupted.setdefault("signal", signum)

    def teleop_quit() -> bool:
        return run.teleop is not None and run.teleop.poll() is not None

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        with Run(options, scenario) as run:
            if sys.stdout.isatty() and options.teleop is None:  # with --teleop, its status line has the terminal
                run.show_progress(sys.stdout)
            run.start()
            on_poll = None if run.live is None else run.live.redraw
            run.wait_for_world(lambda: "signal" in interrupted or teleop_quit(), on_poll)
            if "signal" in interrupted or (run.world.poll() is None and teleop_quit()):
                why = signal.Signals(interrupted["signal"]).name if "signal" in interrupted else "teleop quit"
                say(f"[run] {why}: stopping the world and {len(run.agents)} agent(s)")
                # the world writes its report (outcome interrupted), then the agents and the recorder see it end
                stop_all([run.world], grace=5.0)
                run.wait_for_the_rest()
                code = 128 + interrupted["signal"] if "signal" in interrupted else run.teleop.returncode
                return _conclude(run, code=code)
            run.wait_for_the_rest()
            return _conclude(run)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _conclude(run: Run, code: int | None = None) -> int:
    """Print the report and where it and the recording went; the exit code (``code``: the run was stopped, by a
    signal or the keyboard's quit, and ends with it whatever the world's)."""
    options, world, recorder = run.options, run.world, run.recorder
    if run.live is not None:
        run.live.drain(timeout=2.0)  # the world's last lines before the report
    stopped = code is not None
    code = world.returncode if code is None else code
    report = run.report()
    if report is None:
        say(f"[run] the world exited with code {world.returncode} and wrote no report")
        return code or 1
    report["agent_pids"] = [p.pid for p in run.agents.values()]
    print(format_report(report))
    for robot, agent in run.agents.items():
        if agent.returncode not in (0, None) and not stopped:
            say(f"[run] the agent of {robot} (pid {agent.pid}) exited with code {agent.returncode}")
    if options.report:
        print(f"report: {run.report_path}")
    recorded = recorder is None or recorder.returncode == 0
    if options.record and recorded:
        print(f"recording: {options.record} (open it with: rerun {options.record})")
    if code not in (0, None) and not stopped:
        say(f"[run] the world exited with code {code}: outcome {report.get('outcome')}")
    if not recorded:
        say(
            f"[run] the recorder exited with code {recorder.returncode}: {options.record} is not complete "
            "(its reason is above)"
        )
        return code or 1
    return code if code is not None else 1


def _read(path: str) -> dict[str, Any] | None:
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def format_report(report: dict[str, Any]) -> str:
    lines = [
        f"run {report['run_id']}: {report['scenario']} ({report['mode']}, seed {report['seed']}): "
        f"{report['outcome']} after {report['ticks']} ticks; collisions obstacle {report['collisions']['obstacle']}, "
        f"robot {report['collisions']['robot']}; world pid {report['world_pid']}"
    ]
    for r in report["robots"]:
        clearance = "-" if r["min_clearance"] is None else f"{r['min_clearance']:.3f} m"
        caught = f"caught at tick {r['catch_tick']}" if r["caught"] else r["status"]
        lines.append(
            f"  {r['id']:<10} pid {r['pid']}  {caught:<20} path {r['path_length']:.1f} m  "
            f"clearance {clearance}  missed {r['missed_ticks']}"
        )
    timing = report.get("timing") or {}
    if timing.get("ticks_per_s"):
        tick_ms = timing["tick_ms"]
        lines.append(
            f"  {timing['ticks_per_s']:.1f} ticks/s, tick p50 {tick_ms['p50']:.2f} ms, p99 {tick_ms['p99']:.2f} ms"
        )
    return "\n".join(lines)
