"""Runs nobody else can steer (issue 14): every attack of the issue's table, made on an authenticated run by a
process on the same network, fails, and the run is intact — every robot catches its target, nobody collides, the
report names our agents, the recording holds only the world's ticks."""

import json
import time

import numpy as np
import pytest
import zenoh

from swarm.process.zenoh_transport import agent_config
from swarm.protocol import Join, encode
from swarm.protocol.convert import command
from tests.support.procs import ROOT, credentials_of, endpoint, spawn, stop, wait_for_text
from tests.support.zenoh_tap import Tap

rr = pytest.importorskip("rerun")

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
PACED = ["--moving-step", "0.05", "--max-ticks", "20000"]  # a few seconds: time to attack it


def intact(report: dict, agents) -> None:
    assert report["outcome"] == "caught" and all(r["caught"] for r in report["robots"]), report["robots"]
    assert report["collisions"] == {"obstacle": 0, "robot": 0}
    assert {r["pid"] for r in report["robots"]} == {p.pid for p in agents}  # our agents drove, nobody else
    assert all(r["joins"] == 1 and r["missed_ticks"] == 0 for r in report["robots"])


def serve(tmp_path, run_id: str, world_args: list[str], via_router: bool, log=None):
    """The run's world, listening (direct) or behind a swarm router given the run's credentials: (the endpoint the
    others connect to, the processes started)."""
    if not via_router:
        where = endpoint()
        return where, [spawn(["world", THREE, "--listen", where, "--run-id", run_id, *world_args], log=log)]
    where = endpoint()
    keys = credentials_of(run_id, "world", ["a", "b", "c"]).parent
    router = spawn(
        ["router", "--listen", where, "--credentials", str(keys), "--run-id", run_id], log=tmp_path / "router.log"
    )
    assert wait_for_text(tmp_path / "router.log", "routing on", 30)
    return where, [router, spawn(["world", THREE, "--router", where, "--run-id", run_id, *world_args], log=log)]


@pytest.mark.parametrize("via_router", [False, True], ids=["direct", "through-swarm-router"])
def test_a_process_without_credentials_cannot_even_connect(tmp_path, via_router):
    where, processes = serve(tmp_path, f"locked-{int(via_router)}", ["--join-timeout", "5"], via_router)
    try:
        time.sleep(1.0)
        for login in (None, "wrong"):
            config = agent_config(where)
            if login:
                config.insert_json5("transport/auth/usrpwd", json.dumps({"user": "robot-a", "password": login}))
            started = time.monotonic()
            with pytest.raises(zenoh.ZError):
                zenoh.open(config)
            assert time.monotonic() - started < 5
    finally:
        stop(*processes)


@pytest.mark.parametrize("via_router", [False, True], ids=["direct", "through-swarm-router"])
def test_an_agent_of_one_robot_can_neither_read_nor_steer_nor_forge_anything_of_the_others(tmp_path, via_router):
    """The attacker holds robot c's credentials (an outside agent of c, or a stolen file) and tries every row of
    the table against robots a and b, the agents, the status and the recording — connected to the world itself, or
    to the swarm router that carries the run (which then applies the run's rules)."""
    run_id = f"steer-{int(via_router)}"
    report, log, rrd = tmp_path / "world.json", tmp_path / "world.log", tmp_path / "run.rrd"
    where, served = serve(tmp_path, run_id, ["--report", str(report), *PACED, "--wait-for-recorder"], via_router, log)
    world = served[-1]
    recorder = spawn(["record", "--connect", where, "--run-id", run_id, "--out", str(rrd)])
    agents = [spawn(["agent", "--connect", where, "--run-id", run_id, "--robot", r]) for r in "abc"]
    try:
        with Tap(where, run_id, user="robot-c") as attacker:
            session = attacker.session
            # 1. listen to everything: other robots' commands (and their tokens) never reach us
            sniffed = []
            for expr in (f"swarm/{run_id}/**", f"swarm/{run_id}/cmd/*", "swarm/**"):
                attacker._subscribers.append(session.declare_subscriber(expr, lambda s: sniffed.append(s)))
            # 6. answer joins for robot a ourselves, and 8. present robot a's liveliness before its agent
            forged_replies = []
            rogue = session.declare_queryable(
                f"swarm/{run_id}/join/a",
                lambda q: forged_replies.append(q.payload.to_bytes() if q.payload is not None else b""),
            )
            fake_alive = session.liveliness().declare_token(f"swarm/{run_id}/alive/a")
            assert wait_for_text(log, "running:", 60), log.read_text()
            sense_c = attacker.newest_sense("c")
            deadline = time.monotonic() + 10
            while sense_c is None and time.monotonic() < deadline:
                time.sleep(0.05)
                sense_c = attacker.newest_sense("c")
            tick = sense_c["tick"]
            own = set()  # what we put ourselves (our own session hands it back to our own subscribers)
            for _ in range(3):
                for key, payload in (
                    # 2. command robot a (with the only token we have), on its key and on wildcard keys (11.)
                    (f"swarm/{run_id}/cmd/a", encode(command(tick, (0.0, 0.0), "stolen-or-guessed"))),
                    ("swarm/*/cmd/a", encode(command(tick, (0.0, 0.0), "x"))),
                    (f"swarm/{run_id}/cmd/*", encode(command(tick, (0.0, 0.0), "x"))),
                    # 3./4. end the run for every agent, here and in every run on the network
                    (f"swarm/{run_id}/status", b'{"phase": "ended"}'),
                    (
                        "swarm/*/status",
                        b'{"v":1,"type":"status","phase":"ended","tick":1,"max_ticks":9,'
                        b'"joined":[],"robots":[],"outcome":"caught"}',
                    ),
                    # 5. a sense from the far future for robot a's agent
                    (
                        f"swarm/{run_id}/sense/a",
                        b'{"v":1,"type":"sense","tick":19000,"time":19000.0,"robot":"a",'
                        b'"position":[0,0],"target":null,"target_id":null,"obstacles":[],'
                        b'"peers":[],"deadline":1.0}',
                    ),
                    # 12. a state at tick 5000 for the recording
                    (
                        f"swarm/{run_id}/state",
                        b'{"v":1,"type":"state","tick":5000,"time":5000.0,"robots":[],'
                        b'"obstacles":[],"targets":[],"events":[]}',
                    ),
                ):
                    session.put(key, payload)
                    own.add(payload)
                time.sleep(0.2)
            # 7. join robot a (driven) and b: refused without an answer reaching us, or refused in the reply
            joins = [
                attacker.get(f"join/{r}", encode(Join(robot=r, pid=1, agent="impostor")), timeout=2.0) for r in "ab"
            ]
            assert world.wait(timeout=180) == 0, log.read_text()[-3000:]
            assert recorder.wait(timeout=60) == 0
            for a in agents:
                assert a.wait(timeout=15) == 0
            fake_alive.undeclare()
            rogue.undeclare()
    finally:
        stop(*served, recorder, *agents)
    data = json.loads(report.read_text())
    intact(data, agents)
    mine = {f"swarm/{run_id}/sense/c", f"swarm/{run_id}/status", f"swarm/{run_id}/errors/c"}
    heard = {str(s.key_expr) for s in sniffed if s.payload.to_bytes() not in own}
    assert heard <= mine, heard  # nothing of a or b, no command of anyone
    assert not [q for q in forged_replies if b"impostor" not in q]  # no agent's join ever reached our queryable
    assert all(reply == [] for reply in joins)  # our joins for a and b never reached the world
    assert data["errors_sent"] == 0  # the forged inputs never even reached it
    frame = rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index="tick", contents="/world/**").to_pandas()
    assert frame["tick"].max() == data["ticks"] < 5000  # the recording holds the world's ticks only
    paths = {r: np.array(p) for r, p in data.get("trajectories", {}).items()}
    assert not paths or all(np.isfinite(p).all() for p in paths.values())


def test_a_flood_of_bad_commands_keeps_the_run_going(tmp_path):
    """The agent of robot c floods its own key with bad commands as fast as it can for 4 s: the world reads at
    most 2000 a second, answers at most 20, and the run goes on (the tick rate is measured by swarm perf flood)."""
    where, run_id = endpoint(), "flood"
    report, log = tmp_path / "world.json", tmp_path / "world.log"
    world = spawn(
        [
            "world",
            THREE,
            "--listen",
            where,
            "--run-id",
            run_id,
            "--report",
            str(report),
            "--moving-step",
            "0.03",  # the ticks wait for c (its step timeout) during the flood, so the run lasts through it
            "--max-ticks",
            "100000",
            "--step-timeout",
            "0.5",
            "--rejoin-timeout",  # once a and b are caught, c (the flooder, gone) is not waited for
            "1",
        ],
        log=log,
    )
    agents = [spawn(["agent", "--connect", where, "--run-id", run_id, "--robot", r]) for r in "ab"]
    try:
        with Tap(where, run_id, user="robot-c") as attacker:
            token = attacker.join("c", "flooder")["token"]
            presence = attacker.declare_token("alive/c")
            assert wait_for_text(log, "running:", 60)
            publisher = attacker.session.declare_publisher(f"swarm/{run_id}/cmd/c")
            bad = encode(command(0, (0.0, 0.0), "forged"))
            sent, started = 0, time.monotonic()
            while time.monotonic() - started < 4.0:
                for _ in range(1000):
                    publisher.put(bad)
                sent += 1000
            rate = sent / (time.monotonic() - started)
            time.sleep(1.5)
            answers = [m for _, m in attacker.decoded("error")]
            presence.undeclare()
            publisher.undeclare()
            assert world.wait(timeout=180) == 0, log.read_text()[-2000:]
            assert token
    finally:
        stop(world, *agents)
    data = json.loads(report.read_text())
    print(
        f"flood: {rate:.0f} msg/s for 4 s; the world judged {data['errors_sent']}, dropped "
        f"{data['inputs_dropped_unread']} unread, answered {len(answers)}"
    )
    assert data["robots"][0]["caught"] and data["robots"][1]["caught"]
    assert len(answers) <= 20 * 7  # at most 20 answers a second, and one summary a second
    assert data["errors_sent"] <= 2000 * 7  # at most 2000 a second were read
