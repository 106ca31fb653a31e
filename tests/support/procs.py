"""Helpers for tests that run real processes: free ports, timeouts everywhere, nothing left behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from swarm.process.endpoints import free_port

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "scenarios"
SWARM = [sys.executable, "-m", "swarm.cli"]

__all__ = [
    "ROOT",
    "SCENARIOS",
    "SWARM",
    "alive",
    "children_of",
    "credentials_of",
    "endpoint",
    "free_port",
    "spawn",
    "stop",
    "swarm_command",
    "wait_for_text",
    "with_login",
]


def endpoint() -> str:
    return f"tcp/127.0.0.1:{free_port()}"


CREDENTIALS = Path(tempfile.mkdtemp(prefix="swarm-test-credentials-"))  # one directory per run id, for every test


def credentials_of(run_id: str, user: str, robots: list[str] = ()) -> Path:
    """``user``'s credentials file for run ``run_id`` (the run's directory holds every role ``robots`` need)."""
    from swarm.process.credentials import ensure_credentials, role_file, run_users

    folder = CREDENTIALS / run_id
    ensure_credentials(folder, run_id, [user] + run_users(list(robots)))
    return role_file(folder, user)


def with_login(args: list[str]) -> list[str]:
    """Runs are authenticated by default: a world, agent or recorder a test starts without ``--credentials`` or
    ``--insecure`` logs in with its run's credentials, made here."""
    from swarm.protocol.access import RECORDER, WORLD, robot_user

    verb = args[0] if args else ""
    if verb not in ("world", "agent", "record") or "--credentials" in args or "--insecure" in args:
        return args
    run_id = args[args.index("--run-id") + 1] if "--run-id" in args else "default"
    if verb == "world":
        from swarm.core.scenario import load_scenario

        robots = [r.id for r in load_scenario(args[1]).robots]
        return [*args, "--credentials", str(credentials_of(run_id, WORLD, robots).parent)]
    user = robot_user(args[args.index("--robot") + 1]) if verb == "agent" else RECORDER
    return [*args, "--credentials", str(credentials_of(run_id, user))]


def spawn(args: list[str], log: Path | None = None, **kwargs) -> subprocess.Popen:
    out = open(log, "w") if log is not None else subprocess.DEVNULL
    return subprocess.Popen(
        SWARM + with_login(args),
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        stdout=out,
        stderr=subprocess.STDOUT if log else subprocess.DEVNULL,
        **kwargs,
    )


def children_of(pid: int) -> list[int]:
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == pid:
            found.append(int(entry))
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def wait_for_text(path: Path, text: str, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(errors="replace"):
            return True
        time.sleep(0.05)
    return False


def stop(*processes: subprocess.Popen) -> None:
    for p in processes:
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
        p.wait(timeout=10)


def swarm_command() -> list[str]:
    """The CLI as a subprocess, independent of PATH."""
    return list(SWARM)
