"""Every message of a real run (world and agents over Zenoh, a tap on every key) validates; its sensed bodies and
state bodies carry the world's own velocities."""

import json
import re
import time

from swarm.protocol import (
    Debug,
    Status,
    decode,
    unpack_debug_frames,
)
from tests.support.procs import ROOT, endpoint, spawn, stop
from tests.support.schemas import TYPES, schema_accepts
from tests.support.zenoh_tap import Tap


def test_every_message_of_a_real_run_validates(tmp_path):
    where = endpoint()
    world = spawn(
        [
            "world",
            str(ROOT / "tests" / "scenarios" / "three.toml"),
            "--listen",
            where,
            "--run-id",
            "tap",
            "--wait-for-recorder",
            "--insecure",  # the test's tap sees every message of the run
        ],
        log=tmp_path / "w.log",
    )
    agents = [
        spawn(
            ["agent", "--connect", where, "--run-id", "tap", "--robot", r, "--debug", "--map-every", "5", "--insecure"]
        )
        for r in "abc"
    ]
    try:
        with Tap(where, "tap") as tap:
            token = tap.declare_token("recorder/alive")  # the world waits for a recorder: be it, so we miss nothing
            info = tap.replies("info")
            while not info:
                info = tap.replies("info")  # asked again until the world's queryable has propagated
            info_encoding, info = str(info[0].encoding), [info[0].payload.to_bytes()]
            assert world.wait(timeout=120) == 0
            for a in agents:
                a.wait(timeout=10)
            time.sleep(0.3)
            token.undeclare()
            raw = list(tap.messages)
            attachments = list(tap.attachments)
    finally:
        stop(world, *agents)
    kinds = {json.loads(payload)["type"] for _, payload in raw}
    assert {"sense", "cmd", "state", "status"} <= kinds
    assert tap.encodings == {"application/json"} and info_encoding == "application/json"  # replies too
    for key, payload in raw:
        assert schema_accepts(payload), (key, payload[:200])
        decode(payload, TYPES[json.loads(payload)["type"]])
    assert schema_accepts(info[0])
    # the planning data rides on each cmd and comes back, unchanged, framed in the attachment of the next state
    # (a cmd that came after its tick was stepped, e.g. while the agents' first plans compiled on a loaded machine, is
    # refused as stale: its frame is not passed on)
    stale = {
        (message["robot"], int(re.search(r"'tick' is (\d+)", message["reason"]).group(1)))
        for message in (json.loads(payload) for _, payload in raw)
        if message["type"] == "error" and "(stale)" in message["reason"]
    }
    sent = [(key.rsplit("/", 1)[-1], data) for key, _, data in attachments if "/cmd/" in key]
    sent = [(robot, data) for robot, data in sent if (robot, json.loads(data)["tick"]) not in stale]
    passed_on = [frame for key, _, data in attachments if key.endswith("/state") for frame in unpack_debug_frames(data)]
    assert sent and sorted(passed_on) == sorted(sent)
    debug = [decode(data, Debug) for _, data in sent]
    assert {m.robot for m in debug} == set("abc") and any(m.map is not None for m in debug)
    assert all(schema_accepts(data) for _, data in sent)
    # every sensed body carries the world's velocity: the rock's is zero, a robot's is its last move / dt (dt = 1)
    messages = [json.loads(payload) for _, payload in raw]
    sensed = [b for m in messages if m["type"] == "sense" for b in m["obstacles"] + m["peers"]]
    assert sensed and all(len(b["velocity"]) == 2 for b in sensed)
    assert all(b["velocity"] == [0.0, 0.0] for b in sensed if b["id"] == "rock")
    states = sorted((m for m in messages if m["type"] == "state"), key=lambda m: m["tick"])
    where = {(m["tick"], r["id"]): r["position"] for m in states for r in m["robots"]}
    moved = 0
    for m in states:
        assert all(o["velocity"] == [0.0, 0.0] for o in m["obstacles"])
        for r in m["robots"]:
            before = where.get((m["tick"] - 1, r["id"]), r["position"] if m["tick"] == 0 else None)
            if before is not None:
                assert r["velocity"] == [r["position"][0] - before[0], r["position"][1] - before[1]]
                moved += r["velocity"] != [0.0, 0.0]
    assert moved
    ended = [decode(p, Status) for _, p in raw if json.loads(p)["type"] == "status"]
    assert ended[-1].phase == "ended" and ended[-1].outcome == "caught"
