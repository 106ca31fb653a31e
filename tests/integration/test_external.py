"""Outside agents: the stdlib-only example agent in a mixed run, and a hostile agent that cannot break the run."""

import importlib.util
import json
import math
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from swarm.protocol import Join, encode
from tests.support.procs import ROOT, credentials_of, endpoint, spawn, stop
from tests.support.zenoh_tap import Tap

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
EXAMPLE = str(ROOT / "examples" / "external_agent.py")


def test_example_agent_imports_only_zenoh_and_the_standard_library():
    import ast

    tree = ast.parse(open(EXAMPLE).read())
    imported = {
        alias.name.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.Import) for alias in node.names
    }
    imported |= {
        node.module.split(".")[0] for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module
    }
    assert "zenoh" in imported
    assert imported - {"zenoh"} <= set(sys.stdlib_module_names), imported - set(sys.stdlib_module_names)


def mixed_run(
    tmp_path,
    run_id: str,
    run_args=(),
    agent_args=(),
    agent=(sys.executable, EXAMPLE),
    scenario=THREE,
    robot="c",
    robots=("a", "b", "c"),
) -> tuple[dict, int]:
    """``swarm run`` of ``scenario`` (the three-robot one) with ``robot`` (c) driven by an outside agent (the
    Python example unless ``agent`` names another command; its stderr in outside.log): (report, the agent's pid)."""
    where, report = endpoint(), tmp_path / "run.json"
    login = credentials_of(run_id, f"robot-{robot}", list(robots))  # the run's credentials, made before it starts
    run = spawn(
        [
            "run",
            scenario,
            "--external",
            robot,
            "--listen",
            where,
            "--run-id",
            run_id,
            "--report",
            str(report),
            "--credentials",
            str(login.parent),
            *run_args,
        ],
        log=tmp_path / "run.log",
    )
    outside = subprocess.Popen(
        [
            *agent,
            "--connect",
            where,
            "--run-id",
            run_id,
            "--robot",
            robot,
            "--credentials",
            str(login),
            *agent_args,
        ],
        stdout=subprocess.DEVNULL,
        stderr=open(tmp_path / "outside.log", "w"),
        cwd=tmp_path,
    )
    try:
        assert run.wait(timeout=180) == 0, (tmp_path / "run.log").read_text()[-2000:]
        assert outside.wait(timeout=15) == 0
    finally:
        stop(run, outside)
    return json.loads(report.read_text()), outside.pid


def test_two_soma_agents_and_one_external_agent_finish_a_run(tmp_path):
    data, pid = mixed_run(tmp_path, "mixed")
    by_id = {r["id"]: r for r in data["robots"]}
    assert by_id["c"]["pid"] == pid and by_id["c"]["agent"] == "examples/external_agent.py"
    assert all(r["caught"] for r in data["robots"]) and data["outcome"] == "caught"
    assert data["collisions"] == {"obstacle": 0, "robot": 0}


@pytest.mark.parametrize("how", ["attach", "key"])
def test_an_outside_agents_planning_data_is_recorded(tmp_path, how, monkeypatch):
    """Both ways of docs/protocol.md: debug attached to each cmd, or put on swarm/<run>/debug/<robot>."""
    rr = pytest.importorskip("rerun")
    pytest.importorskip("datafusion", reason="reading .rrd back needs rerun-sdk[catalog] (the test extra)")
    monkeypatch.setenv("HOME", str(tmp_path))
    rrd = tmp_path / "mixed.rrd"
    data, _ = mixed_run(tmp_path, "rec", ["--record", str(rrd)], ["--debug", how])
    assert "skipped a bad message" not in (tmp_path / "run.log").read_text()
    catch_tick = {r["id"]: r for r in data["robots"]}["c"]["catch_tick"]
    frame = rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index="tick", contents="/**").to_pandas()
    c = [r["id"] for r in data["robots"]].index("c")  # its instance and class id in every robot batch

    def ticks_with_c(column):
        rows = frame[["tick", column]].dropna()
        return {tick for tick, items in rows.itertuples(index=False) if c in list(items)}

    # one row per tick it planned (the last may ride on no state)
    assert len(ticks_with_c("/world/robots/waypoints:Points2D:class_ids")) >= catch_tick - 1
    assert len(ticks_with_c("/world/robots/populations:Points2D:class_ids")) >= catch_tick - 1
    plan_ms = frame[["tick", "/metrics/plan_ms:Scalars:scalars"]].dropna()
    assert sum(not np.isnan(values[c]) for _, values in plan_ms.itertuples(index=False)) >= catch_tick - 1


def test_a_hostile_agent_gets_reasons_and_the_run_still_finishes(tmp_path):
    """The protocol's own defences, in an insecure run (anyone may put on any key): every bad input judged, the
    reasons as documented. (An authenticated run keeps such an agent to its own robot's keys: test_security.py.)"""
    where = endpoint()
    report = tmp_path / "world.json"
    world = spawn(
        [
            "world",
            THREE,
            "--listen",
            where,
            "--run-id",
            "hostile",
            "--report",
            str(report),
            "--step-timeout",
            "1",
            "--rejoin-timeout",
            "1",
            "--insecure",
        ],
        log=tmp_path / "w.log",
    )
    agents = [spawn(["agent", "--connect", where, "--run-id", "hostile", "--robot", r, "--insecure"]) for r in "ab"]
    try:
        with Tap(where, "hostile") as tap:
            token = tap.join("c", "hostile-test")["token"]
            deadline = time.monotonic() + 30
            # a second agent may not take over a robot that is driven
            tap_token = tap.declare_token("alive/c")
            time.sleep(0.3)
            refused = tap.ask("join/c", encode(Join(robot="c", pid=1, agent="hostile-test")))
            assert refused["type"] == "error" and "already driven" in refused["reason"]
            sent = 0
            answered_ticks = set()
            while world.poll() is None and time.monotonic() < deadline + 90:
                senses = [
                    m for k, m in tap.decoded("sense") if k.endswith("/sense/c") and m["tick"] not in answered_ticks
                ]
                if not senses:
                    time.sleep(0.01)
                    continue
                sense = senses[-1]
                tick = sense["tick"]
                answered_ticks.add(tick)
                x, y = sense["position"]
                for bad in (
                    b"\xff\xfegarbage",
                    b"\x00\x01 not json",
                    b"{}",
                    b'{"v": 2, "type": "cmd", "tick": 1, "waypoint": [0, 0], "token": "t"}',
                    b'{"v": 1, "type": "cmd"}',
                    json.dumps({"v": 1, "type": "cmd", "tick": tick, "waypoint": [x, y], "token": "forged"}).encode(),
                    json.dumps({"v": 1, "type": "cmd", "tick": max(tick - 1, 0), "waypoint": [x, y], "token": token})
                    .encode()
                    .replace(b'"tick": 0,', b'"tick": 0.5,'),  # stale from tick 1 on (at tick 0: not an integer)
                    json.dumps({"v": 1, "type": "cmd", "tick": tick + 5, "waypoint": [x, y], "token": token}).encode(),
                    b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [NaN, 1], "token": "' + token.encode() + b'"}',
                ):
                    tap.put("cmd/c", bad)
                    sent += 1
                    if len(answered_ticks) <= 2:
                        time.sleep(0.002)  # the first batches paced: the world takes at most 10 000 a second
                tap.put("cmd/zz", b'{"v": 1}')  # a robot that does not exist
                sent += 1
                # out of range: 1 km away -> accepted, clipped, with a warning
                tap.put(
                    "cmd/c",
                    json.dumps(
                        {"v": 1, "type": "cmd", "tick": tick, "waypoint": [x + 1000.0, y + 1000.0], "token": token}
                    ).encode(),
                )
                if len(answered_ticks) <= 2:
                    time.sleep(1.05)  # the first batches in seconds of their own: each one answered in full (20/s)
                if len(answered_ticks) > 25:
                    tap_token.undeclare()  # our hostile agent leaves: robot c is lost, the others go on
                    break
            assert world.wait(timeout=120) == 0
            time.sleep(0.3)
            errors = [m for _, m in tap.decoded("error")]
    finally:
        stop(world, *agents)
    reasons = [e["reason"] for e in errors if e["severity"] == "error"]
    warnings = [e for e in errors if e["severity"] == "warning"]
    data = json.loads(report.read_text())
    # every input that reached the world was judged (Zenoh keeps what a session puts on one key to 10 000 a second)
    assert sent * 0.2 <= data["errors_sent"] <= sent + 1
    assert len(reasons) >= 20 or any(r.startswith("in the last second") for r in reasons)
    for fragment in (
        "not UTF-8",
        "not JSON",
        "protocol version",
        "missing required field `type`",
        "missing required field `tick`",
        "not robot c's join token",
        "stale",
        "future",
        "payload is not JSON",
        "no robot 'zz'",
    ):
        assert any(fragment in r for r in reasons), fragment
    assert warnings and "clipped" in warnings[0]["reason"]
    by_id = {r["id"]: r for r in data["robots"]}
    assert by_id["a"]["caught"] and by_id["b"]["caught"]
    assert by_id["c"]["status"] == "lost"
    assert data["outcome"] == "incomplete"  # target c was never caught: its robot left


def unicycle_paper(tmp_path) -> str:
    """scenarios/paper.toml with its robot made a unicycle that turns at most 90°/s."""
    text = (ROOT / "scenarios" / "paper.toml").read_text()
    robot = '[[robots]]\nid = "r0"\n'
    assert text.count(robot) == 1
    path = tmp_path / "paper_unicycle.toml"
    path.write_text(text.replace(robot, robot + 'kinematics = { kind = "unicycle", max_angular_speed = 90 }\n'))
    return str(path)


def assert_drove_a_unicycle_by_velocity(tmp_path, data: dict, pid: int, agent: str) -> int:
    """The outside agent chose velocity commands by itself (join_ok says unicycle), sent nothing else, and its
    robot caught the target without a collision or a rejected command. Returns the catch tick."""
    r0 = {r["id"]: r for r in data["robots"]}["r0"]
    assert r0["agent"] == agent and r0["pid"] == pid
    assert r0["caught"] and data["outcome"] == "caught", data
    assert data["collisions"] == {"obstacle": 0, "robot": 0} and r0["collisions"] == 0
    assert data["errors_sent"] == 0 and data["warnings_sent"] == 0 and r0["missed_ticks"] == 0
    log = (tmp_path / "outside.log").read_text()
    assert "driving r0 (unicycle) by velocity commands" in log, log
    sent = re.search(r"sent (\d+) velocity and (\d+) waypoint commands", log)
    assert sent, log
    assert int(sent[2]) == 0 and int(sent[1]) >= r0["catch_tick"], log  # one velocity command per tick it moved
    return r0["catch_tick"]


def test_the_example_agent_drives_a_unicycle_by_velocity(tmp_path):
    data, pid = mixed_run(
        tmp_path,
        "unicycle",
        scenario=unicycle_paper(tmp_path),
        robot="r0",
        robots=["r0"],
        agent_args=["--debug", "key"],
    )
    assert_drove_a_unicycle_by_velocity(tmp_path, data, pid, "examples/external_agent.py")


def _example_module():
    spec = importlib.util.spec_from_file_location("external_agent", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_example_agents_velocity_rule():
    """What the docstring of examples/external_agent.py promises: which robots get velocities, and how."""
    agent = _example_module()
    unicycle = {"kind": "unicycle", "max_speed": 0.3, "max_angular_speed": math.pi / 2}
    assert agent.drive_mode("auto", unicycle)[0] == "velocity"
    assert agent.drive_mode("auto", {"kind": "holonomic", "max_speed": 0.3})[0] == "waypoint"
    assert agent.drive_mode("auto", None)[0] == "waypoint"  # a world that sends no kinematics
    assert agent.drive_mode("auto", {"kind": "ackermann", "max_speed": 0.3, "wheelbase": 0.5})[0] == "waypoint"
    assert agent.drive_mode("velocity", {"kind": "ackermann", "max_speed": 0.3, "wheelbase": 0.5})[0] == "waypoint"
    assert agent.drive_mode("velocity", {"kind": "holonomic", "max_speed": 0.3})[0] == "velocity"
    assert agent.drive_mode("waypoint", unicycle)[0] == "waypoint"

    def sense(heading, obstacles=()):
        return {"position": [0.0, 0.0], "heading": heading, "obstacles": list(obstacles), "peers": []}

    drive = agent.Drive(unicycle, 1.0)
    assert drive.toward(sense(0.0), [0.2, 0.0], 0.5, 0.3) == (0.2, 0.0)  # straight ahead: the distance in one tick
    v, omega = drive.toward(sense(0.0), [-1.0, 3.0], 0.5, 0.3)  # 108° off: turn in place, at the turn limit
    assert v == 0.0 and omega == math.pi / 2
    v, omega = drive.toward(sense(0.0), [-1.0, -1.0], 0.5, 0.3)  # behind, to the right
    assert v == 0.0 and omega == -math.pi / 2
    v, omega = drive.toward(sense(0.0), [3.0, 3.0], 0.5, 0.3)  # 45° off: full speed × cos 45°, turn by 45°
    assert math.isclose(v, 0.3 * math.cos(math.pi / 4)) and math.isclose(omega, math.pi / 4)
    wall = [{"id": "w", "position": [1.5, 0.0], "radius": 0.5}]  # 0.5 m ahead of our surface
    assert drive.toward(sense(0.0, wall), [0.3, 0.0], 0.5, 0.3) == (0.0, 0.0)  # 0.3 m on: 0.2 m < margin, stay
    slow = agent.Drive({**unicycle, "max_acceleration": 0.1, "max_angular_acceleration": 0.5}, 1.0)
    assert slow.toward(sense(0.0), [0.3, 0.0], 0.5, 0.3) == (0.1, 0.0)  # from rest: 0.1 m/s² for 1 s
    assert slow.toward(sense(0.0), [-1.0, 3.0], 0.5, 0.3) == (0.0, 0.5)  # braking 0.1, turning 0.5 rad/s²
    x, y = agent.arc_end(0.0, 0.0, 0.0, 1.0, math.pi, 1.0)  # half a circle of radius 1/π
    assert math.isclose(x, 0.0, abs_tol=1e-12) and math.isclose(y, 2 / math.pi)


RUST_DIR = ROOT / "examples" / "rust_agent"
RUST_BIN = RUST_DIR / "target" / "release" / "swarm-rust-agent"


def _rust_agent() -> str | None:
    import os
    import shutil

    if os.environ.get("SWARM_BUILD_RUST") == "1" and shutil.which("cargo"):
        subprocess.run(["cargo", "build", "--release"], cwd=RUST_DIR, check=True, timeout=1200, capture_output=True)
    return str(RUST_BIN) if RUST_BIN.exists() else None


def test_rust_agent_in_a_mixed_run(tmp_path):
    binary = _rust_agent()
    if binary is None:
        pytest.skip("examples/rust_agent is not built (cargo build --release there, or set SWARM_BUILD_RUST=1)")
    data, pid = mixed_run(tmp_path, "rusty", agent=(binary,))
    c = {r["id"]: r for r in data["robots"]}["c"]
    assert c["agent"] == "examples/rust_agent" and c["pid"] == pid and c["caught"]
    assert data["collisions"] == {"obstacle": 0, "robot": 0}


def test_rust_agent_drives_a_unicycle_by_velocity(tmp_path):
    binary = _rust_agent()
    if binary is None:
        pytest.skip("examples/rust_agent is not built (cargo build --release there, or set SWARM_BUILD_RUST=1)")
    data, pid = mixed_run(
        tmp_path, "rusty-unicycle", scenario=unicycle_paper(tmp_path), robot="r0", robots=["r0"], agent=(binary,)
    )
    assert_drove_a_unicycle_by_velocity(tmp_path, data, pid, "examples/rust_agent")


@pytest.mark.parametrize("scenario", ["paper-lidar", "maze"])
def test_the_example_agent_avoids_what_a_lidar_or_a_map_shows_it(scenario):
    """The example reads a lidar robot's scan and the shapes (map segments) in sense, not only discs: through the
    paper's world by lidar it catches its target; in the maze it never touches a wall (it is too simple to get out
    of the cul-de-sac, and the run times out)."""
    import swarm

    command = [sys.executable, EXAMPLE, "--connect", "{connect}", "--run-id", "{run_id}", "--robot", "{robot}"]
    command += ["--credentials", "{credentials}"]
    path = ROOT / "scenarios" / f"{scenario}.toml"
    result = swarm.run(path, processes=True, agents={"r0": command}, max_ticks=400, timeout=240)
    result.assert_no_collision()
    if scenario == "paper-lidar":
        result.assert_caught()
