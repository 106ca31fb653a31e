"""``swarm run``: start the world and one agent process per robot, wait for the end, leave nothing behind.

The launcher never imports zenoh: it only spawns, watches and stops processes. Children are started with
``subprocess`` (never fork after zenoh is loaded), in their own process group, and on Linux they are told to
receive SIGTERM if the launcher itself dies (``PR_SET_PDEATHSIG``), so not even a SIGKILLed launcher leaves
orphans running.
"""

from __future__ import annotations

import ctypes
import json
import os
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm import defaults
from swarm.process.credentials import ensure_credentials, role_file, run_users
from swarm.protocol.access import RECORDER, robot_user

__all__ = ["RunOptions", "format_report", "free_port", "launch", "spawn_child", "stop_all"]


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


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _die_with_parent() -> None:  # runs in the child between fork and exec: no Python-level state touched
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def spawn_child(command: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        command,
        stdin=subprocess.DEVNULL,
        start_new_session=True,  # our own signal handling decides when children stop
        preexec_fn=_die_with_parent if sys.platform.startswith("linux") else None,
    )


def stop_all(processes: list[subprocess.Popen], grace: float) -> None:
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


def launch(options: RunOptions) -> int:
    endpoint = options.listen or f"tcp/127.0.0.1:{free_port()}"
    run_id = options.run_id or f"run-{secrets.token_hex(4)}"
    python = [sys.executable, "-m", "swarm.cli"]
    private = tempfile.mkdtemp(prefix="swarm-run-")  # 0700: the report (unless asked for) and the credentials
    report_path = options.report or os.path.join(private, "report.json")
    if options.insecure:
        world_login = recorder_login = ["--insecure"]
        agent_login = {robot: ["--insecure"] for robot in options.robot_ids}
    else:
        credentials = options.credentials or os.path.join(private, "credentials")
        ensure_credentials(credentials, run_id, run_users(list(options.robot_ids)))
        world_login = ["--credentials", credentials]
        recorder_login = ["--credentials", str(role_file(credentials, RECORDER))]
        agent_login = {r: ["--credentials", str(role_file(credentials, robot_user(r)))] for r in options.robot_ids}
    world_cmd = python + [
        "world",
        options.scenario,
        "--listen",
        endpoint,
        "--run-id",
        run_id,
        "--mode",
        options.mode,
        "--tick-period",
        repr(options.tick_period),
        "--step-timeout",
        repr(options.step_timeout),
        "--join-timeout",
        repr(options.join_timeout),
        "--report",
        report_path,
        *world_login,
    ]
    if options.planner is not None:
        world_cmd += ["--planner", options.planner]
    for flag, value in (
        ("--seed", options.seed),
        ("--moving-step", options.moving_step),
        ("--robots", options.robots),
        ("--max-ticks", options.max_ticks_override),
        ("--rejoin-timeout", options.rejoin_timeout),
    ):
        if value is not None:
            world_cmd += [flag, repr(value)]
    if options.trajectories:
        world_cmd.append("--trajectories")
    if options.record:
        world_cmd.append("--wait-for-recorder")
    world_cmd += list(options.extra_world_args)

    interrupted: dict[str, int] = {}

    def on_signal(signum, _frame):
        interrupted.setdefault("signal", signum)

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    processes: list[subprocess.Popen] = []
    try:
        world = spawn_child(world_cmd)
        processes.append(world)
        recorder = None
        if options.record:
            recorder = spawn_child(
                python
                + [
                    "record",
                    "--connect",
                    endpoint,
                    "--run-id",
                    run_id,
                    "--out",
                    options.record,
                    "--join-timeout",
                    repr(options.join_timeout),
                ]
                + recorder_login
                + (["--viewer"] if options.viewer else [])
                + (["--map-robot", options.map_robot] if options.map_robot else [])
            )
            processes.append(recorder)
        debug = ["--debug", "--map-every", str(options.map_every)] if options.record else []
        ours = [r for r in options.robot_ids if r not in options.external]
        for robot in ours:
            processes.append(
                spawn_child(
                    python
                    + [
                        "agent",
                        "--connect",
                        endpoint,
                        "--run-id",
                        run_id,
                        "--robot",
                        robot,
                        "--join-timeout",
                        repr(options.join_timeout),
                        *agent_login[robot],
                    ]
                    + debug
                    + list(options.extra_agent_args)
                )
            )
        if options.external:
            logins = "; ".join(f"{r}: {' '.join(agent_login[r])}" for r in options.external)
            print(
                f"[run] waiting up to {options.join_timeout:g} s for external agents of {', '.join(options.external)}: "
                f"--connect {endpoint} --run-id {run_id} ({logins})",
                file=sys.stderr,
                flush=True,
            )
        per_tick = options.step_timeout if options.mode == "lockstep" else options.tick_period
        rejoin = options.join_timeout if options.rejoin_timeout is None else options.rejoin_timeout
        budget = options.join_timeout * 2 + rejoin + options.max_ticks * (per_tick + 0.05) + 60
        deadline = time.monotonic() + budget
        while world.poll() is None and "signal" not in interrupted:
            if time.monotonic() > deadline:
                print(f"[run] the world did not finish within {budget:.0f} s; stopping it", file=sys.stderr)
                break
            time.sleep(0.05)
        if "signal" in interrupted:
            name = signal.Signals(interrupted["signal"]).name
            print(f"[run] {name}: stopping the world and {len(processes) - 1} agent(s)", file=sys.stderr, flush=True)
            stop_all([world], grace=5.0)  # the world writes its report, then agents see it end
            stop_all(processes, grace=3.0)
            return 128 + interrupted["signal"]
        if world.poll() is None:
            stop_all([world], grace=5.0)
        # agents leave on their own once the world said the run ended (give them a moment); the recorder
        # may need longer to write out the end of the file
        end = time.monotonic() + 3.0
        for p in processes[1:]:
            try:
                p.wait(timeout=max(0.0, (end + (27.0 if p is recorder else 0.0)) - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        stop_all(processes, grace=2.0)
        code = world.returncode
        report = _read(report_path)
        if report is None:
            print(f"[run] the world exited with code {code} and wrote no report", file=sys.stderr)
            return code or 1
        report["agent_pids"] = [p.pid for p in processes[1:] if p is not recorder]
        print(format_report(report))
        if options.report:
            print(f"report: {report_path}")
        recorded = recorder is None or recorder.returncode == 0
        if options.record and recorded:
            print(f"recording: {options.record} (open it with: rerun {options.record})")
        if code not in (0, None):
            print(f"[run] the world exited with code {code}: outcome {report.get('outcome')}", file=sys.stderr)
        if not recorded:
            print(
                f"[run] the recorder exited with code {recorder.returncode}: {options.record} is not complete "
                "(its reason is above)",
                file=sys.stderr,
            )
            return code or 1
        return code if code is not None else 1
    finally:
        stop_all(processes, grace=2.0)
        for s, handler in previous.items():
            signal.signal(s, handler)
        shutil.rmtree(private, ignore_errors=True)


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
