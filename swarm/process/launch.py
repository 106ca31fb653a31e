"""``swarm run``: start the world and one agent process per robot, wait for the end, leave nothing behind.

The launcher never imports zenoh: it only spawns, watches and stops processes. The world and the recorder are
started with ``subprocess``; the agents are forked from the agent template (``swarm template``,
swarm.agents.template), a child that has imported numpy and the planners but never Zenoh, so each agent starts with
them loaded and shares their pages. Every child runs in its own process group and is told to receive SIGTERM if the
launcher itself dies (``PR_SET_PDEATHSIG``); the launcher is a child subreaper while the template forks, so forked
agents are its own children (it reaps them and reads their exit codes) and not even a SIGKILLed launcher leaves
orphans running.
"""

from __future__ import annotations

import ctypes
import json
import os
import secrets
import select
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm import defaults
from swarm.log import say
from swarm.process.credentials import ensure_credentials, role_file, run_users
from swarm.protocol.access import RECORDER, robot_user

__all__ = [
    "AgentTemplate",
    "ForkedChild",
    "Run",
    "RunOptions",
    "die_with_parent",
    "format_report",
    "free_port",
    "launch",
    "spawn_child",
    "stop_all",
]


@dataclass(frozen=True)
class RunOptions:
    scenario: str
    robot_ids: tuple[str, ...]
    max_ticks: int
    planner: str | None = None
    seed: int | None = None
    mode: str = "lockstep"
    moving_step: float | None = None
    robots: int | None = None
    max_ticks_override: int | None = None
    report: str | None = None
    listen: str | None = None
    tick_period: float = defaults.TICK_PERIOD
    step_timeout: float = defaults.STEP_TIMEOUT
    join_timeout: float = defaults.JOIN_TIMEOUT
    rejoin_timeout: float | None = None
    trajectories: bool = False
    external: tuple[str, ...] = ()
    record: str | None = None
    run_id: str | None = None
    viewer: bool = False
    map_every: int = defaults.MAP_EVERY
    map_robot: str | None = None
    extra_world_args: tuple[str, ...] = ()
    extra_agent_args: tuple[str, ...] = ()
    credentials: str | None = None  # a directory to keep the run's credentials in (default: a private one, removed)
    insecure: bool = False  # no credentials: anyone on the network may join, drive or forge
    agent_start: str = "fork"  # fork: from the agent template (swarm.agents.template); spawn: each its own process


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


PR_SET_PDEATHSIG, PR_SET_CHILD_SUBREAPER, PR_GET_CHILD_SUBREAPER = 1, 36, 37
_LINUX = sys.platform.startswith("linux")


def _prctl(option: int, value: Any) -> int:
    libc = ctypes.CDLL("libc.so.6", use_errno=True)
    return libc.prctl(option, value, 0, 0, 0)


def die_with_parent() -> None:
    """Ask for SIGTERM when our parent dies (``PR_SET_PDEATHSIG``). In a subprocess this runs between fork and exec:
    no Python-level state is touched."""
    try:
        _prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:
        pass


_die_with_parent = die_with_parent


def spawn_child(command: list[str], **kwargs: Any) -> subprocess.Popen:
    return subprocess.Popen(
        command,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # our own signal handling decides when children stop
        preexec_fn=die_with_parent if _LINUX else None,
        **kwargs,
    )


def stop_all(processes: list, grace: float) -> None:
    """SIGTERM what still runs, wait up to ``grace`` seconds, then SIGKILL; always reap."""
    for p in processes:
        if p.poll() is None:
            try:
                p.send_signal(signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + grace
    for p in processes:
        try:
            p.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            pass
    for p in processes:
        if p.poll() is None:
            try:
                p.kill()
            except ProcessLookupError:
                pass
            p.wait(timeout=5)


# -- agents forked from a template ------------------------------------------------------------------------------------


class ForkedChild:
    """An agent forked by the agent template and adopted by this process (a child subreaper): our own child, so
    we wait for it and read its exit code, as with a ``subprocess.Popen`` (the part of its interface used here)."""

    def __init__(self, pid: int, args: list[str]):
        self.pid, self.args = pid, args
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None:
            try:
                pid, status = os.waitpid(self.pid, os.WNOHANG)
            except ChildProcessError:  # not ours (cannot happen once adopted): nothing to wait for
                self.returncode = -1
                return self.returncode
            if pid:
                self.returncode = os.waitstatus_to_exitcode(status)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        delay = 0.0005
        while self.poll() is None:
            if deadline is not None and time.monotonic() >= deadline:
                raise subprocess.TimeoutExpired(self.args, timeout)
            time.sleep(delay)
            delay = min(delay * 2, 0.02)
        return self.returncode

    def send_signal(self, signum: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, signum)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class AgentTemplate:
    """``swarm template``: a child that has imported what agents need except Zenoh and forks agents on request
    (swarm.agents.template). This process becomes a child subreaper for its lifetime, so the forked agents are its
    own children; :meth:`close` ends the template and gives the subreaper setting back."""

    def __init__(self, python: list[str]):
        if not _LINUX:
            raise OSError("forking agents from a template needs Linux (PR_SET_CHILD_SUBREAPER, PR_SET_PDEATHSIG)")
        was = ctypes.c_int(0)
        _prctl(PR_GET_CHILD_SUBREAPER, ctypes.byref(was))
        self._was_subreaper = was.value
        if _prctl(PR_SET_CHILD_SUBREAPER, 1) != 0:
            raise OSError(ctypes.get_errno(), "PR_SET_CHILD_SUBREAPER failed")
        ours, theirs = socket.socketpair()
        self._socket, self._buffer = ours, b""
        try:
            self.process = spawn_child(
                python + ["template", "--control-fd", str(theirs.fileno())], pass_fds=(theirs.fileno(),)
            )
        except BaseException:
            ours.close()
            self._restore()
            raise
        finally:
            theirs.close()

    def spawn(self, argvs: list[list[str]], timeout: float = 60.0) -> list[ForkedChild | None]:
        """Fork one agent running ``swarm <argv>`` for each of ``argvs``; the requests go out at once (the template
        forks while its first children start). ``timeout``: how long the template may take to answer them all (its
        first answer waits for its imports). One entry per argv: the agent, or None where the template could not
        fork it (its reason in ``self.refusals``). Every answer is read, so no forked agent goes untracked. Raises
        OSError when the template stops answering (the agents answered so far are in ``self.forked``; one that did
        not answer in time is killed first, so that the agents it forked and never answered for do not start)."""
        self.forked: list[ForkedChild | None] = []
        self.refusals: list[str] = []
        self._socket.sendall(b"".join(json.dumps({"argv": argv}).encode() + b"\n" for argv in argvs))
        deadline = time.monotonic() + timeout
        for argv in argvs:
            while b"\n" not in self._buffer:
                left = deadline - time.monotonic()
                ready = select.select([self._socket], [], [], left)[0] if left > 0 else []
                if not ready:
                    # the launcher starts the rest itself: the agents forked but not answered for must never run
                    # beside those (the template's death withholds their release)
                    self._kill()
                    raise OSError(f"the agent template did not answer within {timeout:g} s")
                chunk = self._socket.recv(65536)
                if not chunk:
                    raise OSError(f"the agent template exited (code {self.process.poll()})")
                self._buffer += chunk
            line, _, self._buffer = self._buffer.partition(b"\n")
            answer = None
            try:
                answer = json.loads(line)
                self.forked.append(ForkedChild(int(answer["pid"]), argv))
            except (ValueError, TypeError, KeyError):
                reason = answer.get("error") if isinstance(answer, dict) else None
                self.refusals.append(f"the agent template could not fork an agent: {reason or line[:200]!r}")
                self.forked.append(None)
        return self.forked

    def _kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait(timeout=10)

    def close(self) -> None:
        """No more agents: the template leaves (the agents it forked are ours and go on)."""
        self._socket.close()
        try:
            self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            stop_all([self.process], grace=1.0)
        self._restore()

    def _restore(self) -> None:
        _prctl(PR_SET_CHILD_SUBREAPER, self._was_subreaper)


def _listening(endpoint: str) -> bool | None:
    """Whether something listens on a ``tcp/HOST:PORT`` endpoint of this machine (read from /proc, no connection
    made); None when that cannot be told."""
    if not endpoint.startswith("tcp/"):
        return None
    try:
        port = int(endpoint.rsplit(":", 1)[1])
    except ValueError:
        return None
    found = False
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        found = True
        for line in lines:
            fields = line.split()
            if len(fields) > 3 and fields[3] == "0A" and int(fields[1].rsplit(":", 1)[1], 16) == port:
                return True
    return False if found else None


# -- a run --------------------------------------------------------------------------------------------------------


class Run:
    """The processes of one run — the world, the recorder if asked, one agent per robot (forked from the agent
    template, or plain subprocesses with ``agent_start="spawn"``) — started by :meth:`start` and all stopped and
    reaped when the ``with`` block ends. ``swarm run`` (``launch``) and ``swarm perf tick`` both run through here."""

    def __init__(self, options: RunOptions):
        self.options = options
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

    def __enter__(self) -> Run:
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            stop_all(self.processes, grace=2.0)
        finally:
            shutil.rmtree(self.private, ignore_errors=True)

    def _logins(self) -> tuple[list[str], list[str], dict[str, list[str]]]:
        o = self.options
        if o.insecure:
            return ["--insecure"], ["--insecure"], {robot: ["--insecure"] for robot in o.robot_ids}
        credentials = o.credentials or os.path.join(self.private, "credentials")
        ensure_credentials(credentials, self.run_id, run_users(list(o.robot_ids)))
        agents = {r: ["--credentials", str(role_file(credentials, robot_user(r)))] for r in o.robot_ids}
        return ["--credentials", credentials], ["--credentials", str(role_file(credentials, RECORDER))], agents

    def _world_command(self, login: list[str]) -> list[str]:
        o = self.options
        command = self.python + [
            "world",
            o.scenario,
            "--listen",
            self.endpoint,
            "--run-id",
            self.run_id,
            "--mode",
            o.mode,
            "--tick-period",
            repr(o.tick_period),
            "--step-timeout",
            repr(o.step_timeout),
            "--join-timeout",
            repr(o.join_timeout),
            "--report",
            self.report_path,
            *login,
        ]
        if o.planner is not None:
            command += ["--planner", o.planner]
        for flag, value in (
            ("--seed", o.seed),
            ("--moving-step", o.moving_step),
            ("--robots", o.robots),
            ("--max-ticks", o.max_ticks_override),
            ("--rejoin-timeout", o.rejoin_timeout),
        ):
            if value is not None:
                command += [flag, repr(value)]
        if o.trajectories:
            command.append("--trajectories")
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
                repr(o.join_timeout),
            ]
            + login
            + (["--viewer"] if o.viewer else [])
            + (["--map-robot", o.map_robot] if o.map_robot else [])
        )

    def _agent_argv(self, robot: str, login: list[str]) -> list[str]:
        o = self.options
        debug = ["--debug", "--map-every", str(o.map_every)] if o.record else []
        argv = ["agent", "--connect", self.endpoint, "--run-id", self.run_id, "--robot", robot]
        return argv + ["--join-timeout", repr(o.join_timeout), *login] + debug + list(o.extra_agent_args)

    def start(self) -> None:
        """Start every process of the run (the agents of robots that are not ``external``)."""
        o = self.options
        world_login, recorder_login, agent_login = self._logins()
        self.launched_epoch = time.time()
        ours = [r for r in o.robot_ids if r not in o.external]
        template = None
        if ours and o.agent_start == "fork":
            try:  # first, so that its imports run while the world starts
                template = AgentTemplate(self.python)
                self.processes.append(template.process)
            except OSError as exc:
                say(f"[run] cannot fork agents from a template ({exc}): starting each on its own")
        try:
            self.world = spawn_child(self._world_command(world_login))
            self.processes.insert(0, self.world)
            if o.record:
                self.recorder = spawn_child(self._recorder_command(recorder_login))
                self.processes.append(self.recorder)
            if ours:
                self._wait_until_listening(o.join_timeout)
            argvs = {robot: self._agent_argv(robot, agent_login[robot]) for robot in ours}
            if template is not None:
                try:
                    forked = template.spawn(list(argvs.values()))
                except OSError as exc:
                    say(f"[run] {exc}: starting the remaining agents on their own")
                    forked = template.forked
                for refusal in template.refusals:
                    say(f"[run] {refusal}: starting that agent on its own")
                for robot, child in zip(argvs, forked):
                    if child is not None:
                        self.agents[robot] = child
                        self.processes.append(child)
            for robot, argv in argvs.items():
                if robot not in self.agents:
                    self.agents[robot] = spawn_child(self.python + argv)
                    self.processes.append(self.agents[robot])
        finally:
            if template is not None:
                template.close()
                self.processes.remove(template.process)  # reaped
        if o.external:
            logins = "; ".join(f"{r}: {' '.join(agent_login[r])}" for r in o.external)
            say(
                f"[run] waiting up to {o.join_timeout:g} s for external agents of {', '.join(o.external)}: "
                f"--connect {self.endpoint} --run-id {self.run_id} ({logins})"
            )

    def _wait_until_listening(self, timeout: float) -> None:
        """Agents started before the world listens only retry their connection: wait (at most ``timeout`` s, and no
        longer than the world lives) until it does, when that can be told."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and self.world.poll() is None:
            if _listening(self.endpoint) is not False:
                return
            time.sleep(0.02)

    def budget_s(self) -> float:
        """How long the world may take, at most, before it is stopped."""
        o = self.options
        per_tick = o.step_timeout if o.mode == "lockstep" else o.tick_period
        rejoin = o.join_timeout if o.rejoin_timeout is None else o.rejoin_timeout
        return o.join_timeout * 2 + rejoin + o.max_ticks * (per_tick + 0.05) + 60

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


def launch(options: RunOptions) -> int:
    interrupted: dict[str, int] = {}

    def on_signal(signum, _frame):
        interrupted.setdefault("signal", signum)

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    try:
        with Run(options) as run:
            run.start()
            run.wait_for_world(lambda: "signal" in interrupted)
            if "signal" in interrupted:
                name = signal.Signals(interrupted["signal"]).name
                say(f"[run] {name}: stopping the world and {len(run.agents)} agent(s)")
                stop_all([run.world], grace=5.0)  # the world writes its report, then agents see it end
                stop_all(run.processes, grace=3.0)
                return 128 + interrupted["signal"]
            run.wait_for_the_rest()
            return _conclude(run)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _conclude(run: Run) -> int:
    options, world, recorder = run.options, run.world, run.recorder
    code = world.returncode
    report = run.report()
    if report is None:
        say(f"[run] the world exited with code {code} and wrote no report")
        return code or 1
    report["agent_pids"] = [p.pid for p in run.agents.values()]
    print(format_report(report))
    for robot, agent in run.agents.items():
        if agent.returncode not in (0, None):
            say(f"[run] the agent of {robot} (pid {agent.pid}) exited with code {agent.returncode}")
    if options.report:
        print(f"report: {run.report_path}")
    recorded = recorder is None or recorder.returncode == 0
    if options.record and recorded:
        print(f"recording: {options.record} (open it with: rerun {options.record})")
    if code not in (0, None):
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
