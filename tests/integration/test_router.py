"""swarm router: a Zenoh router from pip carries a whole run, the world and its agents on different endpoints."""

import json
import signal
import time

import pytest

from tests.support.procs import ROOT, endpoint, spawn, stop, wait_for_text


def test_a_run_through_swarm_router_with_world_and_agents_on_different_endpoints(tmp_path):
    router_at, world_at = endpoint(), endpoint()
    router = spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / "router.log")
    world, agents = None, []
    try:
        assert wait_for_text(tmp_path / "router.log", "routing on", timeout=30)
        report = tmp_path / "report.json"
        world = spawn(
            [
                "world",
                str(ROOT / "tests" / "scenarios" / "three.toml"),
                "--listen",
                world_at,
                "--connect",
                router_at,
                "--run-id",
                "routed",
                "--insecure",
                "--report",
                str(report),
            ],
            log=tmp_path / "world.log",
        )
        # the agents know only the router's endpoint
        agents = [
            spawn(["agent", "--connect", router_at, "--run-id", "routed", "--robot", rid, "--insecure"])
            for rid in ("a", "b", "c")
        ]
        assert world.wait(timeout=120) == 0
        for a in agents:
            a.wait(timeout=30)
        data = json.loads(report.read_text())
        assert data["outcome"] == "caught"
        assert data["collisions"] == {"obstacle": 0, "robot": 0}
        router.send_signal(signal.SIGINT)
        assert router.wait(timeout=30) == 0
        assert "stopped" in (tmp_path / "router.log").read_text()
    finally:
        stop(router, *(p for p in (world, *agents) if p is not None))


def test_swarm_router_refuses_a_missing_config_in_one_line(tmp_path):
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "swarm.cli", "router", "--zenoh-config", str(tmp_path / "nope.json5")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "no such file" in result.stderr


def test_a_world_behind_a_router_that_is_not_up_says_so_and_says_when_it_connects(tmp_path):
    # found by a tester from the docs alone: such a world said only "behind the router …" until its join timeout
    router_at, log = endpoint(), tmp_path / "world.log"
    world = spawn(
        ["world", str(ROOT / "tests" / "scenarios" / "three.toml"), "--router", router_at, "--run-id", "late"]
        + ["--insecure", "--join-timeout", "30"],
        log=log,
    )
    router = None
    try:
        assert wait_for_text(log, f"not connected to the router {router_at} yet", timeout=30), log.read_text()
        router = spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / "router.log")
        assert wait_for_text(log, f"connected to the router {router_at}\n", timeout=30), log.read_text()
    finally:
        stop(world, *([router] if router else []))
    assert "Traceback" not in log.read_text()


def test_a_router_restarted_mid_run_is_ridden_through_by_world_agents_and_recorder(tmp_path):
    """The router that carries a whole run is killed mid-run and started again 1 s later on the same endpoint: the
    world (behind it) pauses with every robot lost, the agents and the recorder wait for the world, everybody
    reconnects by themselves, the agents join again, and the run ends caught. No tick passed while nobody drove a
    robot, so the recording, which waited too, has every tick but the one or two on their way when the router
    died, marked as missed."""
    rr = pytest.importorskip("rerun")
    router_at, log, report, rrd = endpoint(), tmp_path / "world.log", tmp_path / "report.json", tmp_path / "run.rrd"

    def start_router(n: int):
        started = spawn(["router", "--listen", router_at, "--insecure"], log=tmp_path / f"router-{n}.log")
        assert wait_for_text(tmp_path / f"router-{n}.log", "routing on", timeout=30)
        return started

    router = start_router(1)
    world = spawn(
        ["world", str(ROOT / "tests" / "scenarios" / "three.toml"), "--router", router_at, "--run-id", "restart"]
        + ["--insecure", "--report", str(report), "--mode", "realtime", "--tick-period", "0.05"]
        + ["--moving-step", "0.3", "--wait-for-recorder"],
        log=log,
    )
    recorder = spawn(
        ["record", "--connect", router_at, "--run-id", "restart", "--out", str(rrd), "--insecure"],
        log=tmp_path / "rec.log",
    )
    agents = [
        spawn(
            ["agent", "--connect", router_at, "--run-id", "restart", "--robot", rid, "--insecure"],
            log=tmp_path / f"agent-{rid}.log",
        )
        for rid in "abc"
    ]
    try:
        assert wait_for_text(log, "running:", timeout=60), log.read_text()
        time.sleep(1.0)
        router.kill()
        router.wait(timeout=10)
        time.sleep(1.0)
        router = start_router(2)
        assert world.wait(timeout=120) == 0, log.read_text()[-3000:]
        for rid, agent in zip("abc", agents):
            assert agent.wait(timeout=30) == 0, (tmp_path / f"agent-{rid}.log").read_text()[-2000:]
        assert recorder.wait(timeout=60) == 0, (tmp_path / "rec.log").read_text()[-2000:]
    finally:
        stop(router, world, recorder, *agents)
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"]), log.read_text()[-2000:]
    for robot in data["robots"]:
        assert len(robot["lost_ticks"]) == 1 and len(robot["rejoin_ticks"]) == 1, robot
    print("lost and rejoined at: " + ", ".join(f"{r['lost_ticks']} {r['rejoin_ticks']}" for r in data["robots"]))
    frame = rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index="tick", contents="/**").to_pandas()
    ticks = set(frame[["tick", "/world/robots/bodies:Ellipses2D:centers"]].dropna()["tick"])
    missing = sorted(set(range(data["ticks"] + 1)) - ticks)
    # only a state in flight when the router died may be gone (seen once: the tick before the pause), and it is marked
    lost = data["robots"][0]["lost_ticks"][0]
    assert len(missing) <= 2 and all(lost - 2 <= t <= lost for t in missing), (missing, lost)
    events = frame["/events:TextLog:text"].dropna().explode().astype(str)
    for t in missing:
        assert (
            events.str.contains(f"recorder missed the state of tick {t} ").any()
            or events.str.contains("recorder missed the state of ticks").any()
        )
