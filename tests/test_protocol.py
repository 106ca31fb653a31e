"""The wire protocol: schemas are the generated ones, real messages validate, hostile payloads are refused."""

import json
import time

import jsonschema
import numpy as np
import pytest

from swarm import protocol
from swarm.planning.observation import Observation, Sensed
from swarm.protocol import ProtocolError, decode, encode, parse_command
from tests.procs import ROOT, endpoint, spawn, stop
from tests.zenoh_tap import Tap

SCHEMA_DIR = ROOT / "docs" / "schemas"


def test_committed_schemas_are_the_generated_ones(tmp_path):
    protocol.write_schemas(str(tmp_path))
    generated = {p.name: p.read_text() for p in tmp_path.glob("*.json")}
    committed = {p.name: p.read_text() for p in SCHEMA_DIR.glob("*.json")}
    assert generated == committed, "run: python -m swarm.protocol docs/schemas"
    for text in committed.values():
        jsonschema.Draft202012Validator.check_schema(json.loads(text))


def validate(message: dict) -> None:
    jsonschema.validate(message, protocol.SCHEMAS[message["type"]], cls=jsonschema.Draft202012Validator)


def test_builders_match_their_schemas():
    obs = Observation(
        3,
        3.0,
        "r0",
        np.array([1.0, 2.0]),
        np.array([5.0, 5.0]),
        Sensed(("o",), np.array([[2.0, 2.0]]), np.array([0.5])),
    )
    validate(protocol.sense_message(obs, target_id="t", deadline=2.0))
    validate(protocol.command_message(3, [1.1, 2.1], "tok", plan_ms=0.5))
    validate(protocol.join_request("r0", 12, "x"))
    validate(protocol.error_message("nope", robot="r0", key="k", tick=None))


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
        ],
        log=tmp_path / "w.log",
    )
    agents = [
        spawn(["agent", "--connect", where, "--run-id", "tap", "--robot", r, "--debug", "--map-every", "5"])
        for r in "abc"
    ]
    try:
        with Tap(where, "tap") as tap:
            token = tap.declare_token("recorder/alive")  # the world waits for a recorder: be it, so we miss nothing
            info = tap.ask("info")  # asked again until the world's queryable has propagated
            assert world.wait(timeout=120) == 0
            for a in agents:
                a.wait(timeout=10)
            time.sleep(0.3)
            token.undeclare()
            messages = tap.decoded()
            attachments = list(tap.attachments)
    finally:
        stop(world, *agents)
    kinds = {m["type"] for _, m in messages}
    assert {"sense", "cmd", "state", "status"} <= kinds
    for _key, message in messages:
        validate(message)
    # the planning data rides on each cmd and comes back, unchanged, framed in the attachment of the next state
    sent = [(key.rsplit("/", 1)[-1], data) for key, _, data in attachments if "/cmd/" in key]
    passed_on = [
        frame for key, _, data in attachments if key.endswith("/state") for frame in protocol.unpack_debug_frames(data)
    ]
    assert sent and sorted(passed_on) == sorted(sent)
    debug = [json.loads(data) for _, data in sent]
    assert {m["robot"] for m in debug} == set("abc") and any("map" in m for m in debug)
    for message in debug:
        validate(message)
    validate(info)
    ended = [m for _, m in messages if m["type"] == "status" and m["phase"] == "ended"]
    assert ended and ended[-1]["outcome"] == "caught"


@pytest.mark.parametrize(
    "payload, reason",
    [
        (None, "empty payload"),
        (b"x" * (protocol.MAX_PAYLOAD + 1), "exceeds"),
        (b"\xff\xfe", "not UTF-8"),
        (b"{", "not JSON"),
        (b"[1, 2]", "must be a JSON object"),
        (b'{"type": "cmd"}', "protocol version 1 expected"),
        (b'{"v": 2, "type": "cmd"}', "protocol version 1 expected"),
        (b'{"v": 1, "type": "sense"}', "'cmd' expected"),
        (b'{"v": 1, "type": "cmd", "waypoint": [0, 0], "token": "t"}', "'tick' is missing"),
        (b'{"v": 1, "type": "cmd", "tick": "3", "waypoint": [0, 0], "token": "t"}', "must be an integer"),
        (b'{"v": 1, "type": "cmd", "tick": true, "waypoint": [0, 0], "token": "t"}', "must be an integer"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [0], "token": "t"}', "must be [x, y]"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [NaN, 0], "token": "t"}', "not a number"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [Infinity, 0], "token": "t"}', "not a number"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [1e300, 0], "token": "t"}', "finite numbers below"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": ["a", 0], "token": "t"}', "two numbers"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [0, 0]}', "'token' is missing"),
        (b'{"v": 1, "type": "cmd", "tick": 99999999999999999999, "waypoint": [0, 0], "token": "t"}', "out of range"),
        (
            b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [1%s, 0], "token": "t"}' % (b"0" * 400),
            "401 digits is out of range",
        ),
        (
            b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [0, 0], "token": "t", "plan_ms": -1%s}' % (b"0" * 30),
            "out of range",
        ),
        (b"[" * 100000, "exceeds"),
        (b"[" * 5000 + b"]" * 5000, "not JSON"),  # nesting deeper than the parser allows
    ],
)
def test_hostile_commands_are_refused_with_a_reason(payload, reason):
    with pytest.raises(ProtocolError) as info:
        parse_command(payload)
    assert reason in str(info.value)


def test_floats_round_trip_bit_for_bit():
    values = [0.1, 1 / 3, 2.0**-1074, 12345.678901234567]
    assert json.loads(encode({"x": values}))["x"] == values
    assert decode(encode({"v": 1, "type": "cmd"}), "cmd")["type"] == "cmd"


def test_debug_frames_round_trip_and_broken_framing_is_refused():
    frames = {"a": b'{"x":1}', "robot.2": b"", "c": bytes(range(256))}
    assert protocol.unpack_debug_frames(protocol.pack_debug_frames(frames)) == list(frames.items())
    assert protocol.unpack_debug_frames(b"") == []
    packed = protocol.pack_debug_frames({"a": b"12345"})
    for broken, reason in [
        (packed[:3], "truncated frame header"),
        (packed[:-1], "runs past the end"),
        (protocol.pack_debug_frames({"a b": b"1"}), "no valid robot id"),
        (b"\x02\x00\x01\x00\x00\x00\xff\xfe1", "no valid robot id"),
    ]:
        with pytest.raises(ProtocolError, match=reason):
            protocol.unpack_debug_frames(broken)


def test_world_passes_debug_attachments_on_only_with_accepted_commands(tmp_path):
    """An attachment rides with the state after the tick its command was accepted at; one on a refused command
    (wrong token) or over the size limit is never passed on, and the run goes on."""
    where = endpoint()
    world = spawn(
        [
            "world",
            str(ROOT / "tests" / "scenarios" / "three.toml"),
            "--listen",
            where,
            "--run-id",
            "att",
            "--step-timeout",
            "0.5",
        ],
        log=tmp_path / "w.log",
    )
    agents = [spawn(["agent", "--connect", where, "--run-id", "att", "--robot", r, "--debug"]) for r in "ab"]
    try:
        with Tap(where, "att") as tap:
            token = tap.join("c", "attacher")["token"]
            presence = tap.declare_token("alive/c")
            deadline, answered = time.monotonic() + 60, []
            while world.poll() is None and time.monotonic() < deadline and len(answered) < 3:
                sense = tap.newest_sense("c")
                if sense is None or sense["tick"] in answered:
                    time.sleep(0.005)
                    continue
                tick = sense["tick"]
                x, y = sense["position"]
                good = protocol.encode(protocol.command_message(tick, [x + 0.3, y], token))
                forged = protocol.encode(protocol.command_message(tick, [x + 0.3, y], "not-the-token"))
                tap.session.put("swarm/att/cmd/c", forged, attachment=b"forged")
                tap.session.put(
                    "swarm/att/cmd/c",
                    good,
                    attachment=[b"big " * 20_000, b"ours %d" % tick, b"ours %d" % tick][len(answered)],
                )
                answered.append(tick)
            while time.monotonic() < deadline and not any(m["tick"] > answered[-1] for _, m in tap.decoded("state")):
                time.sleep(0.005)  # our last command is applied before c leaves
            presence.undeclare()
            assert world.wait(timeout=60) == 0, (tmp_path / "w.log").read_text()[-2000:]
            frames = [
                (json.loads(state)["tick"], robot, data)
                for key, state, attachment in tap.attachments
                if key.endswith("/state")
                for robot, data in protocol.unpack_debug_frames(attachment)
            ]
            warnings = [
                m["reason"] for _, m in tap.decoded("error") if m["robot"] == "c" and m["severity"] == "warning"
            ]
    finally:
        stop(world, *agents)
    ours = [(tick, data) for tick, robot, data in frames if robot == "c"]
    assert ours == [(t + 1, b"ours %d" % t) for t in answered[1:]]  # with the state after the tick it was planned for
    assert any("debug attachment of 80000 bytes exceeds" in w for w in warnings)
    assert {robot for _, robot, _ in frames} == {"a", "b", "c"}  # the agents' own data went on as usual


def test_debug_arrays_packed_or_plain_read_the_same_and_bad_packing_is_refused():
    population = np.array([[1.25, -2.5], [3.0, 4.125]])
    values = np.arange(9.0).reshape(3, 3)
    base = {
        "v": 1,
        "type": "debug",
        "tick": 4,
        "robot": "r0",
        "position": [0.0, 0.0],
        "waypoint": [0.1, 0.0],
        "plan_ms": 0.4,
    }
    packed = {
        **base,
        "population_f32": protocol.packed_f32(population),
        "map": protocol.map_surface([0.0, 0.0], 0.5, values),
    }
    plain = {
        **base,
        "population": population.tolist(),
        "map": {"origin": [0.0, 0.0], "cell": 0.5, "cells": 3, "values": values.ravel().tolist()},
    }
    for message in (packed, plain):
        validate(message)
        parsed = protocol.parse_debug(encode(message), "r0")
        assert np.array_equal(parsed["population"], population) and np.array_equal(
            parsed["map"]["values"], values.ravel()
        )
    nan = protocol.packed_f32(np.array([1.0, np.nan]))
    for broken, reason in [
        ({**packed, "population": [[1, 2]]}, "not both"),
        ({**base, "population_f32": "***"}, "not valid base64"),
        ({**base, "population_f32": 12}, "must be a base64 string"),
        ({**base, "population_f32": protocol.packed_f32(np.zeros(3))[:-4] + "AAA="}, "float32 values expected"),
        ({**base, "population_f32": nan}, "finite numbers"),
        (
            {**base, "map": {**packed["map"], "values_f32": protocol.packed_f32(np.zeros(8))}},
            "9 float32 values expected",
        ),
        (
            {**base, "map": {"origin": [0, 0], "cell": 0.5, "cells": 3}},
            r"'map.values' \(or 'map.values_f32'\) is missing",
        ),
    ]:
        with pytest.raises(ProtocolError, match=reason):
            protocol.parse_debug(encode(broken), "r0")
