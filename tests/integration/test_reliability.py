"""Faults and hostile input: killed, hung and restarted agents, a killed world, fuzzing, isolation, two hosts."""

import json
import os
import shutil
import signal
import subprocess
import time
import uuid

import numpy as np
import pytest
import zenoh

from swarm.protocol import Join, encode
from swarm.protocol.convert import command
from tests.support.procs import ROOT, SWARM, alive, children_of, endpoint, spawn, stop, wait_for_text, with_login
from tests.support.zenoh_tap import Tap

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
SLOW = ["--moving-step", "0.02", "--max-ticks", "20000"]  # a run that lasts a few seconds


def start_run(tmp_path, run_id, *extra):  # extra may hold --insecure
    where = endpoint()
    report = tmp_path / f"{run_id}.json"
    log = tmp_path / f"{run_id}.log"
    world = spawn(
        ["world", THREE, "--listen", where, "--run-id", run_id, "--report", str(report), *SLOW, *extra], log=log
    )
    return where, world, report, log


def agent(where, run_id, robot, log=None):
    return spawn(["agent", "--connect", where, "--run-id", run_id, "--robot", robot], log=log)


def test_killed_agent_is_noticed_fast_and_a_restarted_one_rejoins(tmp_path):
    where, world, report, log = start_run(tmp_path, "kill")
    agents = {r: agent(where, "kill", r) for r in "abc"}
    replacement = None
    try:
        assert wait_for_text(log, "running:", 60)
        time.sleep(0.5)
        agents["c"].send_signal(signal.SIGKILL)
        killed_at = time.time()
        assert wait_for_text(log, "c lost", 10)
        time.sleep(0.5)
        replacement = agent(where, "kill", "c", log=tmp_path / "c2.log")
        assert wait_for_text(tmp_path / "c2.log", "joined run kill", 30)
        assert world.wait(timeout=180) == 0
        assert replacement.wait(timeout=10) == 0
    finally:
        stop(world, *agents.values(), *([replacement] if replacement else []))
    data = json.loads(report.read_text())
    c = {r["id"]: r for r in data["robots"]}["c"]
    detection = c["lost_at"][0] - killed_at
    print(f"SIGKILL detected after {detection * 1e3:.0f} ms")
    assert 0 <= detection < 10.0  # how fast is measured (printed above), not asserted: the machine may be loaded
    assert c["joins"] == 2 and c["pid"] == replacement.pid
    assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"])  # c continued and caught its target


def test_hung_agent_holds_then_is_lost_and_the_run_completes(tmp_path):
    where, world, report, log = start_run(tmp_path, "hung", "--step-timeout", "0.5", "--rejoin-timeout", "1")
    agents = {r: agent(where, "hung", r) for r in "abc"}
    try:
        assert wait_for_text(log, "running:", 60)
        time.sleep(0.5)
        agents["b"].send_signal(signal.SIGSTOP)
        stopped_at = time.time()
        assert world.wait(timeout=180) == 0
    finally:
        if agents["b"].poll() is None:
            agents["b"].send_signal(signal.SIGCONT)
        stop(world, *agents.values())
    data = json.loads(report.read_text())
    robots = {r["id"]: r for r in data["robots"]}
    assert robots["a"]["caught"] and robots["c"]["caught"]
    b = robots["b"]
    assert b["status"] == "lost" and not b["caught"]
    assert b["missed_ticks"] >= 1  # it held at the lockstep deadline before its lease ran out
    detection = b["lost_at"][0] - stopped_at
    print(f"hung agent detected after {detection * 1e3:.0f} ms (link lease 1000 ms)")
    assert detection < 10.0  # the 1 s lease, not the 30 s join timeout (the figure is printed above)
    assert data["outcome"] == "incomplete"


def test_killed_world_stops_every_agent_and_the_launcher_says_why(tmp_path):
    log = tmp_path / "run.log"
    run = spawn(["run", THREE, *SLOW], log=log)
    try:
        assert wait_for_text(log, "running:", 60)
        children = children_of(run.pid)
        worlds = [pid for pid in children if " world " in " ".join(open(f"/proc/{pid}/cmdline").read().split("\0"))]
        assert len(worlds) == 1 and len(children) == 4
        os.kill(worlds[0], signal.SIGKILL)
        killed = time.monotonic()
        code = run.wait(timeout=30)
        agents = [pid for pid in children if pid != worlds[0]]
        while any(alive(pid) for pid in agents) and time.monotonic() - killed < 10:
            time.sleep(0.05)
        assert not any(alive(pid) for pid in agents)
        assert time.monotonic() - killed < 15.0  # agents left on the world's death, not on a timeout of their own
    finally:
        stop(run)
    text = log.read_text()
    assert code != 0
    assert "the world exited with code -9" in text
    assert text.count("world disappeared") == 3  # every agent said why it left


def fuzz_payloads(rng: np.random.Generator, token: str, count: int):
    """(key suffix, payload) pairs, none of them a valid command."""
    bad_json = [
        b"",
        b"null",
        b"[]",
        b'"cmd"',
        b"1",
        b"{}",
        b'{"v": 1}',
        b'{"v": "1", "type": "cmd"}',
        b'{"v": 1, "type": "sense"}',
        b'{"v": 1, "type": "cmd", "tick": 1}',
        b'{"v": 1, "type": "cmd", "waypoint": [0, 0]}',
        b"[" * 3000 + b"]" * 3000,
    ]
    robots = ["c", "c", "c", "a", "zz", "r-unknown", "b"]
    for k in range(count):
        kind = k % 9
        robot = robots[int(rng.integers(len(robots)))]
        if kind == 0:
            payload = rng.bytes(int(rng.integers(0, 300)))
        elif kind == 1:
            payload = bad_json[int(rng.integers(len(bad_json)))]
        elif kind == 2:
            value = [b"NaN", b"Infinity", b"-Infinity", b"1e999", b"1e308", b'"x"', b"true", b"null"][
                int(rng.integers(8))
            ]
            payload = (
                b'{"v": 1, "type": "cmd", "tick": 3, "waypoint": ['
                + value
                + b', 0], "token": "'
                + token.encode()
                + b'"}'
            )
        elif kind == 3:
            payload = json.dumps(
                {"v": 1, "type": "cmd", "tick": int(rng.integers(10**6, 10**9)), "waypoint": [0.0, 0.0], "token": token}
            ).encode()
        elif kind == 4:
            payload = json.dumps(
                {"v": 1, "type": "cmd", "tick": -int(rng.integers(1, 100)), "waypoint": [0.0, 0.0], "token": token}
            ).encode()
        elif kind == 5:
            payload = json.dumps(
                {"v": 1, "type": "cmd", "tick": 5, "waypoint": [1.0, 1.0], "token": uuid.uuid4().hex}
            ).encode()
            robot = "ab"[k % 2]  # forged commands for the robots our agents drive
        elif kind == 6:
            payload = b"{" + b'"x": 1,' * 12000 + b'"v": 1}'  # oversized
        elif kind == 7:
            payload = json.dumps({"v": 1, "type": "cmd", "tick": 10**30, "waypoint": [0, 0], "token": token}).encode()
        else:
            payload = json.dumps(
                {"v": 1, "type": "cmd", "tick": 3, "waypoint": [float(rng.normal()), 1e12], "token": token}
            ).encode()
        yield robot, payload


def _world_output_floods(rng: np.random.Generator, count: int):
    """(key, payload) pairs on the keys only the world may put on, and on wildcard keys: a forged status that ends
    the run, a state from the far future, senses for other robots, errors, joins answered as if by the world."""
    good_status = (
        b'{"v":1,"type":"status","phase":"ended","tick":9,"max_ticks":20000,"joined":[],"robots":[],"outcome":"caught"}'
    )
    future_state = (
        b'{"v":1,"type":"state","tick":19999,"time":19999.0,"robots":[],"obstacles":[],"targets":[],"events":[]}'
    )
    far_sense = (
        b'{"v":1,"type":"sense","tick":19000,"time":19000.0,"robot":"a","position":[0,0],"target":null,'
        b'"target_id":null,"obstacles":[],"peers":[],"deadline":1.0}'
    )
    keys = ["status", "state", "sense/a", "sense/b", "errors/a", "cmd/*", "**", "world/alive", "join/a", "info"]
    payloads = [good_status, future_state, far_sense, rng.bytes(64)]
    for k in range(count):
        key = keys[k % len(keys)]
        yield (f"swarm/*/{key}" if k % 3 == 0 else f"swarm/fuzz/{key}"), payloads[int(rng.integers(len(payloads)))]


@pytest.mark.parametrize("secure", [True, False], ids=["authenticated", "insecure"])
def test_fuzzing_every_world_key_changes_nothing(tmp_path, secure):
    """10 000 hostile commands from the agent of robot c. Authenticated, also 1 000 hostile messages on the world's
    own keys and on wildcard keys, while a recorder records: none of it moves anything, misleads an agent or
    enters the recording (insecure runs keep only the protocol's defences: docs/protocol.md, Security)."""
    login = [] if secure else ["--insecure"]
    rrd = tmp_path / "fuzz.rrd"
    where, world, report, log = start_run(
        tmp_path,
        "fuzz",
        "--trajectories",
        "--step-timeout",
        "0.5",
        "--rejoin-timeout",
        "1",
        "--wait-for-recorder",
        *login,
    )
    agents = [spawn(["agent", "--connect", where, "--run-id", "fuzz", "--robot", r, *login]) for r in "ab"]
    recorder = spawn(["record", "--connect", where, "--run-id", "fuzz", "--out", str(rrd), *login])
    rng = np.random.default_rng(20261213)
    sent = forged = 0
    try:
        with Tap(where, "fuzz", user="robot-c" if secure else None) as tap:
            token = tap.join("c", "fuzzer")["token"]
            presence = tap.declare_token("alive/c")
            # hostile queries: joins with garbage payloads and for robots that do not exist, and the info key
            query_answers = 0
            for k in range(200):
                key = ["join/c", "join/zz", "join/a", "info"][k % 4]
                payload = [
                    rng.bytes(20),
                    b"{}",
                    encode(Join(robot="c", pid=1, agent="x")),
                    b'{"v":1,"type":"join","robot":"q"}',
                ][k % 4]
                time.sleep(0.006)  # the world takes at most 200 queries a second per key and session
                query_answers += len(tap.get(key, payload, timeout=2.0))
            flood_started = time.monotonic()
            for k, (robot, payload) in enumerate(fuzz_payloads(rng, token, 10_000)):
                tap.session.put(f"swarm/fuzz/cmd/{robot}", payload, congestion_control=zenoh.CongestionControl.BLOCK)
                sent += robot == "c" or not secure  # authenticated, only c's own key reaches the world
                if k % 500 == 499:
                    time.sleep(0.05)
            if secure:
                for key, payload in _world_output_floods(rng, 1000):
                    tap.session.put(key, payload)
                    forged += 1
                fake_world = tap.session.liveliness().declare_token("swarm/fuzz/world/alive")
            flooded_for = time.monotonic() - flood_started
            time.sleep(2.0)  # the world says, a second later at most, what it did not answer one by one
            errors = [m for _, m in tap.decoded("error") if "/cmd/" in m["key"]]
            presence.undeclare()  # the fuzzer leaves: c is lost, the run can end
            assert world.wait(timeout=180) == 0, log.read_text()[-3000:]
            assert recorder.wait(timeout=60) == 0
            for a in agents:
                assert a.wait(timeout=15) == 0  # they left at the world's real end, not at a forged one
            if secure:
                fake_world.undeclare()
    finally:
        stop(world, recorder, *agents)
    data = json.loads(report.read_text())
    judged, dropped = data["errors_sent"], data["inputs_dropped_unread"]
    print(
        f"{sent} hostile commands reached the world in {flooded_for:.1f} s (+{forged} forged world messages): "
        f"{len(errors)} answers, {judged} judged, {dropped} dropped unread; {query_answers} query replies"
    )
    # the world judged or dropped what reached it; Zenoh let through at most 10 000 a second per key
    assert sent >= 3_000 and 100 <= judged + dropped <= sent
    assert all(e["reason"] and e["severity"] == "error" for e in errors)
    summaries = [e for e in errors if e["reason"].startswith("in the last second")]
    assert summaries and len(errors) - len(summaries) <= 20 * (flooded_for + 3) * 5  # answers capped (5 robot keys)
    # every query got an answer; authenticated, c may ask only for itself (the rest never reach the world)
    assert query_answers == (50 if secure else 200)
    robots = {r["id"]: r for r in data["robots"]}
    assert robots["a"]["caught"] and robots["b"]["caught"] and robots["c"]["status"] == "lost"
    c_path = np.array(data["trajectories"]["c"])
    assert np.all(c_path == c_path[0])  # no hostile command ever moved c
    assert data["collisions"] == {"obstacle": 0, "robot": 0}
    if secure:  # the recording holds the world's ticks only
        import rerun as rr

        frame = rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index="tick", contents="/world/**").to_pandas()
        assert frame["tick"].max() == data["ticks"]


def test_two_insecure_runs_on_one_endpoint_do_not_see_each_other(tmp_path):
    """Run ids keep insecure runs apart on one network. (An authenticated world takes only its own run's users,
    so another run's agents cannot even connect through it.)"""
    hub = endpoint()
    report_one, report_two = tmp_path / "one.json", tmp_path / "two.json"
    # run one is the hub of the other's traffic too, so it must outlast it: make it slow
    one = spawn(
        ["world", THREE, "--listen", hub, "--run-id", "one", "--report", str(report_one), *SLOW, "--insecure"],
        log=tmp_path / "one.log",
    )
    two = spawn(
        [
            "world",
            THREE,
            "--listen",
            endpoint(),
            "--connect",
            hub,
            "--run-id",
            "two",
            "--report",
            str(report_two),
            "--insecure",
        ],
        log=tmp_path / "two.log",
    )
    # all of them through the first world's port
    agents = [
        spawn(["agent", "--connect", hub, "--run-id", run, "--robot", r, "--insecure"])
        for run in ("one", "two")
        for r in "abc"
    ]
    try:
        assert two.wait(timeout=120) == 0
        assert one.wait(timeout=120) == 0
    finally:
        stop(one, two, *agents)
    first, second = json.loads(report_one.read_text()), json.loads(report_two.read_text())
    assert {r["pid"] for r in first["robots"]} == {p.pid for p in agents[:3]}
    assert {r["pid"] for r in second["robots"]} == {p.pid for p in agents[3:]}
    for report in (first, second):  # no stray traffic of the other run: at most late commands of a loaded machine
        reasons = [r["last_rejection"] for r in report["robots"] if r["last_rejection"]]
        assert all("(stale)" in reason for reason in reasons), reasons
        assert report["errors_sent"] == 0 or reasons, report["errors_sent"]
    assert first["outcome"] == second["outcome"] == "caught"


def _netns_available() -> str | None:
    if shutil.which("ip") is None:
        return "no 'ip' command"
    name = f"swp{os.getpid()}"
    result = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True)
    if result.returncode != 0:
        return f"ip netns not permitted here: {result.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return None


@pytest.mark.skipif(_netns_available() is not None, reason=str(_netns_available()))
def test_world_and_agents_on_two_hosts_over_tcp(tmp_path):
    tag = f"{os.getpid() % 10000}"
    hosts, veth = (f"swworld{tag}", f"swagents{tag}"), (f"vw{tag}", f"va{tag}")
    subnet = f"10.{200 + os.getpid() % 50}.{os.getpid() % 250}"
    world_ip, agent_ip = f"{subnet}.1", f"{subnet}.2"

    def ip(*args):
        subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)

    try:
        for host in hosts:
            ip("netns", "add", host)
        ip("link", "add", veth[0], "type", "veth", "peer", "name", veth[1])
        for host, end, address in zip(hosts, veth, (world_ip, agent_ip)):
            ip("link", "set", end, "netns", host)
            ip("-n", host, "addr", "add", f"{address}/30", "dev", end)
            ip("-n", host, "link", "set", end, "up")
            ip("-n", host, "link", "set", "lo", "up")
        report = tmp_path / "world.json"
        where = f"tcp/{world_ip}:7447"
        in_host = lambda host: ["ip", "netns", "exec", host]  # noqa: E731
        world = subprocess.Popen(
            in_host(hosts[0])
            + SWARM
            + with_login(["world", THREE, "--listen", where, "--run-id", "hosts", "--report", str(report)]),
            cwd=ROOT,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        agents = [
            subprocess.Popen(
                in_host(hosts[1])
                + SWARM
                + with_login(["agent", "--connect", where, "--run-id", "hosts", "--robot", r]),
                cwd=ROOT,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
            for r in "abc"
        ]
        try:
            assert world.wait(timeout=120) == 0
            for a in agents:
                assert a.wait(timeout=15) == 0
        finally:
            stop(world, *agents)
        data = json.loads(report.read_text())
        assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"])
    finally:
        for host in hosts:
            subprocess.run(["ip", "netns", "del", host], capture_output=True, timeout=10)


def test_wildcard_queries_get_a_reason_and_do_not_hurt_the_world(tmp_path):
    where = endpoint()
    world = spawn(["world", THREE, "--listen", where, "--run-id", "wild", "--join-timeout", "5", "--insecure"])
    try:
        with Tap(where, "wild") as tap:
            answer = tap.ask("join/**", b'{"v":1,"type":"join","robot":"a"}')
            time.sleep(0.05)  # the world takes at most 200 joins a second per robot and session
            assert (
                answer["type"] == "error" and "a join must be asked on swarm/wild/join/<robot id>" in answer["reason"]
            )
            assert json.loads(tap.get("join/a", encode(Join(robot="a", pid=1, agent="t")))[0])["type"] == "join_ok"
            assert world.poll() is None
    finally:
        stop(world)


PAPER = str(ROOT / "scenarios" / "paper.toml")
PAPER_PACED = ["--mode", "realtime", "--tick-period", "0.015"]  # 214 ticks ≈ 3 s: time to lose the robot mid-run


def _leave(how: str, agent_process, tap_token) -> None:
    if how == "sigkill":
        agent_process.send_signal(signal.SIGKILL)
    elif how == "sigterm":
        agent_process.send_signal(signal.SIGTERM)
    else:  # a hand-driven agent simply goes away: its liveliness token is undeclared
        tap_token.undeclare()


def _drive_by_hand(tap, token: str, robot: str, ticks: int) -> None:
    """Answer ``ticks`` sense messages with a hold command (an agent that joined and then leaves)."""
    answered = set()
    deadline = time.monotonic() + 30
    while len(answered) < ticks and time.monotonic() < deadline:
        sense = tap.newest_sense(robot)
        if sense is not None and sense["tick"] not in answered:
            answered.add(sense["tick"])
            tap.put(f"cmd/{robot}", encode(command(sense["tick"], sense["position"], token)))
        time.sleep(0.005)
    assert len(answered) >= ticks, "the world never sent sense messages to the hand-driven agent"


@pytest.mark.parametrize("how", ["sigkill", "sigterm", "leave"])
def test_the_last_robot_lost_waits_for_its_agent_and_continues_when_it_rejoins(tmp_path, how):
    """paper.toml has one robot: losing its agent must pause the run, not crash the world (issue 14)."""
    where, run_id = endpoint(), f"last-{how}"
    report, log = tmp_path / "world.json", tmp_path / "world.log"
    world = spawn(
        [
            "world",
            PAPER,
            "--listen",
            where,
            "--run-id",
            run_id,
            "--report",
            str(report),
            *PAPER_PACED,
            "--rejoin-timeout",
            "60",
        ],
        log=log,
    )
    first = replacement = None
    try:
        with Tap(where, run_id, user="viewer") as tap, Tap(where, run_id, user="robot-r0") as hand:
            presence = None
            if how == "leave":  # an agent of ours, by hand: it joins, drives a little, and goes
                token = hand.join("r0", "hand")["token"]
                presence = hand.declare_token("alive/r0")
                _drive_by_hand(hand, token, "r0", 20)
            else:
                first = agent(where, run_id, "r0", log=tmp_path / "first.log")
                assert wait_for_text(log, "running:", 60)
                time.sleep(1.0)
            _leave(how, first, presence)
            assert wait_for_text(log, "waiting up to 60 s for an agent to rejoin", 10), log.read_text()[-2000:]
            paused_at = max((m["tick"] for _, m in tap.decoded("state")), default=0)
            time.sleep(1.0)  # paused: no tick passes while nobody drives the robot
            assert max(m["tick"] for _, m in tap.decoded("state")) == paused_at
            assert world.poll() is None
            replacement = agent(where, run_id, "r0", log=tmp_path / "second.log")
            assert world.wait(timeout=120) == 0, log.read_text()[-3000:]
            assert replacement.wait(timeout=10) == 0
    finally:
        stop(world, *[p for p in (first, replacement) if p is not None])
    text = log.read_text()
    assert "Traceback" not in text and "internal error" not in text, text[-3000:]
    data = json.loads(report.read_text())
    r0 = data["robots"][0]
    assert data["outcome"] == "caught" and r0["caught"] and r0["joins"] == 2 and r0["pid"] == replacement.pid
    assert len(r0["lost_at"]) == 1
    # no claim on contacts: the replacement starts with no velocity estimates, and restarted next to a moving obstacle
    # it may touch it on its first tick (in-process, a fresh planner at tick 36-43 of paper.toml touches obstacle 5),
    # so whether it does depends on the tick the first agent was killed at


def test_the_last_robot_lost_for_good_ends_the_run_with_no_agents(tmp_path):
    where = endpoint()
    report, log = tmp_path / "world.json", tmp_path / "world.log"
    world = spawn(
        [
            "world",
            PAPER,
            "--listen",
            where,
            "--run-id",
            "gone",
            "--report",
            str(report),
            *PAPER_PACED,
            "--rejoin-timeout",
            "1.5",
        ],
        log=log,
    )
    robot = agent(where, "gone", "r0")
    try:
        assert wait_for_text(log, "running:", 60)
        time.sleep(0.5)
        robot.send_signal(signal.SIGKILL)
        lost_at = time.monotonic()
        assert world.wait(timeout=30) == 1  # no_agents: the documented non-zero exit
        waited = time.monotonic() - lost_at
    finally:
        stop(world, robot)
    text = log.read_text()
    assert "Traceback" not in text and "internal error" not in text, text[-3000:]
    assert "no agent rejoined within 1.5 s" in text
    assert waited >= 1.5
    data = json.loads(report.read_text())
    assert data["outcome"] == "no_agents"
    r0 = data["robots"][0]
    assert r0["status"] == "lost" and not r0["caught"] and r0["steps"] == data["ticks"] > 0


def test_a_second_world_for_the_same_run_id_refuses_to_start_and_the_first_goes_on(tmp_path):
    where, world, report, log = start_run(tmp_path, "twin")
    agents = [agent(where, "twin", r) for r in "abc"]
    second_log = tmp_path / "second.log"
    try:
        assert wait_for_text(log, "running:", 60)
        second = spawn(["world", THREE, "--listen", endpoint(), "--connect", where, "--run-id", "twin"], log=second_log)
        assert second.wait(timeout=30) == 4  # refused
        assert world.wait(timeout=180) == 0
    finally:
        stop(world, *agents)
    text = second_log.read_text()
    assert "a world for run 'twin' is already alive on this network; not starting" in text and "Traceback" not in text
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught" and {r["pid"] for r in data["robots"]} == {p.pid for p in agents}
