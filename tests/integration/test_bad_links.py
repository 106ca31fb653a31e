"""Links that delay and links that break, through a TCP proxy (tests/support/tcp_proxy.py) between some agents and
the world: 50 ms ± 10 ms each way, and a connection cut (reset) with new ones refused for 3 s."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np

from tests.support.golden_trajectories import case_id, digest, load
from tests.support.procs import ROOT, endpoint, free_port, spawn, stop, wait_for_text

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")


def start_proxy(tmp_path, to: str, *flags: str) -> tuple[subprocess.Popen, str]:
    """A proxy to the world's endpoint ``to``; (its process, the endpoint agents behind it connect to)."""
    port = free_port()
    log = tmp_path / "proxy.log"
    proxy = subprocess.Popen(
        [sys.executable, "-m", "tests.support.tcp_proxy", "--listen", f"127.0.0.1:{port}", "--to", to.split("/")[1]]
        + list(flags),
        cwd=ROOT,
        stdin=subprocess.DEVNULL,
        stdout=open(log, "w"),
        stderr=subprocess.STDOUT,
    )
    if not wait_for_text(log, "listening", timeout=30):
        stop(proxy)
        raise AssertionError(log.read_text())
    return proxy, f"tcp/127.0.0.1:{port}"


def run_through(tmp_path, run_id: str, world_flags: list[str], slow: str = "ab", during=None) -> dict:
    """The three-robot run, the agents of ``slow`` behind a proxy (the flags of ``world_flags[...]``), the others
    straight to the world; ``during(proxy, world_log)`` runs once the world is running. The world's report."""
    where, report, world_log = endpoint(), tmp_path / "world.json", tmp_path / "world.log"
    proxy_flags, world_flags = world_flags
    world = spawn(
        ["world", THREE, "--listen", where, "--run-id", run_id, "--report", str(report), "--trajectories"]
        + world_flags,
        log=world_log,
    )
    proxy, behind = start_proxy(tmp_path, where, *proxy_flags)
    agents = [
        spawn(
            ["agent", "--connect", behind if robot in slow else where, "--run-id", run_id, "--robot", robot],
            log=tmp_path / f"agent-{robot}.log",
        )
        for robot in "abc"
    ]
    try:
        assert wait_for_text(world_log, "running:", timeout=60), world_log.read_text()[-2000:]
        if during is not None:
            during(proxy, world_log)
        assert world.wait(timeout=180) == 0, world_log.read_text()[-3000:]
        for robot, agent in zip("abc", agents):
            assert agent.wait(timeout=30) == 0, (tmp_path / f"agent-{robot}.log").read_text()[-2000:]
    finally:
        stop(world, proxy, *agents)
    return json.loads(report.read_text())


def test_a_lockstep_run_over_a_slow_link_gives_the_loopback_trajectories_bit_for_bit(tmp_path):
    data = run_through(tmp_path, "slow-lockstep", (["--delay-ms", "50", "--jitter-ms", "10"], ["--step-timeout", "30"]))
    paths = {robot: np.array(path, dtype=float) for robot, path in data["trajectories"].items()}
    golden = load()[case_id("tests/scenarios/three.toml", "soma", None, None)]
    assert {"ticks": data["ticks"], "outcome": data["outcome"], "sha256": digest(paths)} == golden
    assert all(r["missed_ticks"] == 0 for r in data["robots"])
    print(f"lockstep over 50 ± 10 ms: {data['timing']['ticks_per_s']:.1f} ticks/s")


def test_a_realtime_run_over_a_slow_link_counts_late_commands_and_never_collides(tmp_path):
    """At 10 ticks a second a command 100 ms late (two delayed legs) is applied a tick late or the robot holds; the
    run still ends caught, without a contact."""
    data = run_through(
        tmp_path,
        "slow-realtime",
        (["--delay-ms", "50", "--jitter-ms", "10"], ["--mode", "realtime", "--tick-period", "0.1"]),
    )
    by_id = {r["id"]: r for r in data["robots"]}
    assert data["outcome"] == "caught" and data["collisions"] == {"obstacle": 0, "robot": 0}
    print("missed ticks: " + ", ".join(f"{r}: {by_id[r]['missed_ticks']}" for r in "abc"))
    assert all(by_id[r]["missed_ticks"] > 0 for r in "ab")  # they did come late, and held


def test_a_cut_connection_is_ridden_through_and_the_robot_rejoins(tmp_path):
    """c's connection is reset and new ones refused for 3 s: c is lost at once (its session broke), holds, and is
    driven again once the proxy takes connections; the run ends caught."""
    cut_at = {}

    def cut(proxy, world_log):
        time.sleep(1.0)
        proxy.send_signal(signal.SIGUSR1)
        cut_at["t"] = time.time()

    data = run_through(
        tmp_path,
        "cut",
        (["--cut-s", "3"], ["--mode", "realtime", "--tick-period", "0.05", "--moving-step", "0.25"]),
        slow="c",
        during=cut,
    )
    c = {r["id"]: r for r in data["robots"]}["c"]
    assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"])
    assert len(c["lost_ticks"]) == 1 and len(c["rejoin_ticks"]) == 1 and c["joins"] == 2, c
    lost_after = c["lost_at"][0] - cut_at["t"]
    print(f"c lost {lost_after:.2f} s after the cut at tick {c['lost_ticks'][0]}, rejoined at {c['rejoin_ticks'][0]}")
    assert lost_after < 1.5
    assert (c["rejoin_ticks"][0] - c["lost_ticks"][0]) * 0.05 >= 2.5  # held while the proxy refused it
    c_log = (tmp_path / "agent-c.log").read_text()
    assert "the world is back after" in c_log and "rejoined run cut" in c_log, c_log
