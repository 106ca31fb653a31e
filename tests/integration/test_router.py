"""swarm router: a Zenoh router from pip carries a whole run, the world and its agents on different endpoints."""

import json
import signal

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
