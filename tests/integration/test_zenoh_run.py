"""Integration: the world and the robots as real processes over Zenoh on loopback."""

import json
import signal
import time

import numpy as np
import pytest

from tests.support.procs import ROOT, alive, children_of, credentials_of, endpoint, spawn, stop, wait_for_text

PAPER = str(ROOT / "scenarios" / "paper.toml")
THREE = str(ROOT / "tests" / "scenarios" / "three.toml")


def test_three_robot_processes(tmp_path):
    report = tmp_path / "run.json"
    run = spawn(["run", THREE, "--report", str(report)])
    try:
        assert run.wait(timeout=120) == 0
    finally:
        stop(run)
    data = json.loads(report.read_text())
    pids = [r["pid"] for r in data["robots"]]
    assert len(set(pids)) == 3 and data["world_pid"] not in pids
    assert data["outcome"] == "caught"
    assert all(r["caught"] for r in data["robots"])
    assert data["collisions"] == {"obstacle": 0, "robot": 0}


def test_sigterm_to_the_launcher_leaves_no_process(tmp_path):
    log = tmp_path / "run.log"
    run = spawn(["run", PAPER, "--max-ticks", "100000", "--moving-step", "0.01"], log=log)
    try:
        assert wait_for_text(log, "running:", timeout=60), log.read_text()
        children = children_of(run.pid)
        assert len(children) == 2  # the world and one agent
        run.send_signal(signal.SIGTERM)
        assert run.wait(timeout=30) == 128 + signal.SIGTERM
        deadline = time.monotonic() + 10
        while any(alive(pid) for pid in children) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(alive(pid) for pid in children)
    finally:
        stop(run)


def test_agent_started_before_the_world_still_joins(tmp_path):
    where = endpoint()
    report = tmp_path / "world.json"
    agent = spawn(["agent", "--connect", where, "--run-id", "early", "--robot", "r0"])
    try:
        time.sleep(1.5)
        assert agent.poll() is None  # still trying
        world = spawn(
            ["world", PAPER, "--listen", where, "--run-id", "early", "--moving-step", "0.4", "--report", str(report)]
        )
        try:
            assert world.wait(timeout=120) == 0
            assert agent.wait(timeout=10) == 0
        finally:
            stop(world)
    finally:
        stop(agent)
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught" and data["robots"][0]["pid"] == agent.pid


def test_agent_leaves_within_3_s_when_the_world_dies(tmp_path):
    where = endpoint()
    log = tmp_path / "world.log"
    world = spawn(
        ["world", PAPER, "--listen", where, "--run-id", "doomed", "--moving-step", "0.01", "--max-ticks", "100000"],
        log=log,
    )
    agent_log = tmp_path / "agent.log"
    agent = spawn(  # a world gone for 1 s is given up (default: 10 s, for links that are cut and come back)
        ["agent", "--connect", where, "--run-id", "doomed", "--robot", "r0", "--world-grace", "1"], log=agent_log
    )
    try:
        assert wait_for_text(log, "running:", timeout=60)
        time.sleep(0.5)
        world.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        code = agent.wait(timeout=10)
        # it left because the world went (its 1 s grace), not by timing out on its own (30 s)
        assert time.monotonic() - killed < 8.0
        assert code == 3
        assert "world disappeared" in agent_log.read_text()
    finally:
        stop(world, agent)


def test_an_unknown_robot_is_refused_with_a_reason(tmp_path):
    where = endpoint()
    world = spawn(["world", PAPER, "--listen", where, "--run-id", "x", "--join-timeout", "5", "--insecure"])
    log = tmp_path / "agent.log"
    try:
        agent = spawn(["agent", "--connect", where, "--run-id", "x", "--robot", "nobody", "--insecure"], log=log)
        assert agent.wait(timeout=30) == 4
        assert "no robot 'nobody' in this run" in log.read_text()
    finally:
        stop(world)


def test_an_agent_whose_credentials_the_world_does_not_know_cannot_connect(tmp_path):
    import json

    where = endpoint()
    world = spawn(["world", PAPER, "--listen", where, "--run-id", "y", "--join-timeout", "5"])
    log = tmp_path / "agent.log"
    # a login the world's users never hold (written apart from the run's directory, which the world reads)
    forged = tmp_path / "robot-nobody.json"
    login = json.loads(credentials_of("y", "robot-r0", ["r0"]).read_text())
    forged.write_text(json.dumps({**login, "user": "robot-nobody", "password": "made-up"}))
    try:
        agent = spawn(
            ["agent", "--connect", where, "--run-id", "y", "--robot", "nobody", "--credentials", str(forged),
             "--join-timeout", "10"], log=log,
        )  # fmt: skip
        assert agent.wait(timeout=30) == 4  # refused, not unreachable: the world's listener answers
        text = log.read_text()
        assert f"{where} refused robot-nobody's credentials" in text and "Traceback" not in text
    finally:
        stop(world)


def test_an_agent_with_a_stale_password_is_told_at_once_that_the_world_refused_it(tmp_path):
    """The right robot, a password of an earlier run's credentials: refused within seconds, not after the join
    timeout, with a line that says so (exit code 4); no world at all is still 'cannot reach' (exit code 3)."""
    import json

    where = endpoint()
    world = spawn(["world", PAPER, "--listen", where, "--run-id", "stale", "--join-timeout", "20"])
    stale = tmp_path / "robot-r0.json"
    login = json.loads(credentials_of("stale", "robot-r0", ["r0"]).read_text())
    stale.write_text(json.dumps({**login, "password": "an-old-password"}))
    log = tmp_path / "agent.log"
    try:
        time.sleep(1.0)  # the world listens
        started = time.monotonic()
        agent = spawn(["agent", "--connect", where, "--run-id", "stale", "--robot", "r0", "--credentials", str(stale),
                       "--join-timeout", "30"], log=log)  # fmt: skip
        assert agent.wait(timeout=30) == 4
        assert time.monotonic() - started < 10, "waited for the join timeout instead"
        text = log.read_text()
        assert f"{where} refused robot-r0's credentials: it answers, but not to them" in text, text
        assert "Traceback" not in text
    finally:
        stop(world)
    nobody = endpoint()
    agent = spawn(["agent", "--connect", nobody, "--run-id", "stale", "--robot", "r0", "--credentials", str(stale),
                   "--join-timeout", "2"], log=log)  # fmt: skip
    assert agent.wait(timeout=30) == 3 and f"cannot reach {nobody}" in log.read_text()


@pytest.mark.parametrize(
    "args",
    [
        ["world", PAPER, "--listen", "http://x"],
        ["world", PAPER, "--run-id", "a/b"],
        ["agent", "--robot", "r0", "--connect", "tcp/127.0.0.1:99999"],
        ["run", PAPER, "--external", "zz"],
        ["run", PAPER, "--mode", "fast"],
        ["run", PAPER, "--record", "x.rrd", "--maps", "zz"],
        ["run", PAPER, "--record", "x.rrd", "--maps", "r0,zz"],
        ["run", PAPER, "--maps", "r0"],
        ["record", "--out", "x.rrd", "--maps", "a b"],
        ["record", "--out", "x.rrd", "--maps", "a,,b"],
    ],
)
def test_bad_process_flags_are_one_line(args, tmp_path):
    log = tmp_path / "out.log"
    p = spawn(args, log=log)
    try:
        assert p.wait(timeout=30) == 2
    finally:
        stop(p)
    text = log.read_text()
    assert len(text.strip().splitlines()) == 1 and "Traceback" not in text, text


def _perf_tick(*extra: str) -> dict:
    """``swarm perf tick`` of 3 robots for 20 ticks (with ``extra`` options): its JSON report."""
    import subprocess

    from tests.support.procs import SWARM

    result = subprocess.run(
        SWARM + ["perf", "tick", "--robots", "3", "--ticks", "20", "--json", *extra],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return json.loads(result.stdout)


def test_perf_tick_reports_throughput_latency_startup_and_memory():
    data = _perf_tick()
    assert data["robots"] == 3 and data["ticks"] == 20 and data["missed_ticks"] == 0
    assert data["ticks_per_s"] > 0 and data["tick_ms"]["p99"] >= data["tick_ms"]["p50"] > 0
    assert 0 < data["startup_s"] < 60 and 10 < data["rss_mb_per_robot"] < 1000
    assert set(data["breakdown_ms"]) == {"world_publish", "wait_for_commands", "world_step", "agent_plan"}
    plans = data["breakdown_ms"]["agent_plan"]["p50"] / data["floor"]["plan_ms"]["p50"]
    assert data["run_plan_over_alone"] == pytest.approx(plans) and data["run_plan_over_alone"] > 0


def test_perf_tick_runs_every_robot_on_the_planner_it_is_given():
    data = _perf_tick("--planner", "greedy")
    assert data["planner"] == "greedy" and data["ticks"] == 20 and data["missed_ticks"] == 0
    assert data["floor"]["plan_ms"]["p50"] < 0.08  # a greedy step, not a SOMA plan (0.1-0.5 ms)
    assert data["breakdown_ms"]["agent_plan"]["p50"] < 0.08  # the agents' own reports: they ran greedy too


def test_circle_swap_8_over_zenoh_has_no_collision(tmp_path):
    report = tmp_path / "run.json"
    run = spawn(
        ["run", str(ROOT / "scenarios" / "circle-swap-8.toml"), "--report", str(report), "--step-timeout", "10"]
    )
    try:
        assert run.wait(timeout=300) == 0
    finally:
        stop(run)
    data = json.loads(report.read_text())
    assert len({r["pid"] for r in data["robots"]}) == 8
    assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"])
    assert data["collisions"] == {"obstacle": 0, "robot": 0}
    assert all(r["min_clearance"] > 0 for r in data["robots"])


def test_realtime_mode_keeps_its_period_and_applies_late_commands(tmp_path):
    from swarm.protocol import encode
    from swarm.protocol.convert import command
    from tests.support.zenoh_tap import Tap

    where = endpoint()
    report = tmp_path / "rt.json"
    world = spawn(
        [
            "world",
            str(ROOT / "tests" / "scenarios" / "three.toml"),
            "--listen",
            where,
            "--run-id",
            "rt",
            "--mode",
            "realtime",
            "--tick-period",
            "0.05",
            "--max-ticks",
            "60",
            "--trajectories",
            "--report",
            str(report),
        ],
        log=tmp_path / "w.log",
    )
    agents = [spawn(["agent", "--connect", where, "--run-id", "rt", "--robot", r]) for r in "ab"]
    try:
        with Tap(where, "rt", user="robot-c") as tap:
            token = tap.join("c", "late")["token"]
            deadline = time.monotonic() + 30
            presence = tap.declare_token("alive/c")
            answered = set()
            while world.poll() is None and time.monotonic() < deadline + 30:
                sense = tap.newest_sense("c")
                if sense is None or sense["tick"] in answered:
                    time.sleep(0.005)
                    continue
                answered.add(sense["tick"])
                x, y = sense["position"]
                # always one tick late: in realtime mode the world applies it at the next tick
                late = max(sense["tick"] - 1, 0)
                tap.put("cmd/c", encode(command(late, [x + 0.3, y], token)))
            assert world.wait(timeout=60) == 0
            errors = [m for _, m in tap.decoded("error") if m["robot"] == "c" and m["severity"] == "error"]
            presence.undeclare()
    finally:
        stop(world, *agents)
    data = json.loads(report.read_text())
    assert data["mode"] == "realtime" and data["ticks"] >= 1
    # the period, not the agents, sets the pace: a tick never ends early (how much later is the machine's load)
    assert data["timing"]["tick_ms"]["p50"] >= 0.95 * 50
    c_path = np.array(data["trajectories"]["c"])
    assert c_path[-1][0] > c_path[0][0] + 1.0  # the late commands moved c
    assert not [e for e in errors if "stale" in e["reason"]]  # tick - 1 is on time in realtime mode
