"""The wire protocol: one definition from which code, schemas and doc follow; they agree on every tricky input;
real messages validate; hostile payloads are refused with a reason."""

import json

import jsonschema
import numpy as np
import pytest

from swarm.contracts import Observation, Sensed
from swarm.protocol import (
    MAX_PAYLOAD,
    Cmd,
    Debug,
    Join,
    JoinOk,
    ProtocolError,
    Sense,
    State,
    decode,
    encode,
    pack_debug_frames,
    pack_f32,
    unpack_debug_frames,
)
from swarm.protocol import docs as protocol_docs
from swarm.protocol.convert import command, debug_data, map_surface, sense_from_observation
from swarm.protocol.messages import MESSAGE_TYPES
from tests.support.procs import ROOT
from tests.support.schemas import SCHEMAS, TYPES, schema_accepts


def test_schemas_and_doc_tables_are_the_generated_ones():
    assert protocol_docs.main(["--check"]) == 0, "run: python -m swarm.protocol.docs"
    for schema in SCHEMAS.values():
        jsonschema.Draft202012Validator.check_schema(schema)
    doc = (ROOT / "docs" / "protocol.md").read_text()
    for name in TYPES:
        assert f"<!-- fields:{name} -->" in doc, f"docs/protocol.md has no field table for {name}"


def decoder_accepts(payload: bytes, kind: type) -> bool:
    try:
        decode(payload, kind)
        return True
    except ProtocolError:
        return False


CMD = {"v": 1, "type": "cmd", "tick": 3, "waypoint": [1.0, 2.0], "token": "t"}
STATE = {
    "v": 1,
    "type": "state",
    "tick": 2,
    "time": 2.0,
    "robots": [
        {"id": "a", "position": [0, 0], "radius": 0.5, "status": "active", "clearance": 1.0, "target_distance": 3.0}
    ],
    "obstacles": [{"id": "1", "position": [1, 1], "radius": 0.5, "detected_by": ["a"]}],
    "targets": [{"id": "t", "position": [3, 3], "caught": False}],
    "events": [{"kind": "detect", "robot": "a", "other": "1", "detail": ""}],
}
STATUS = {"v": 1, "type": "status", "phase": "running", "tick": 0, "max_ticks": 10, "joined": ["a"], "robots": ["a"]}
DEBUG = {"v": 1, "type": "debug", "tick": 4, "robot": "a", "position": [0, 0], "waypoint": [0.1, 0], "plan_ms": 0.4}


def edit(message: dict, path: str, value) -> bytes:
    """``message`` with the field at a dotted path (list indices as numbers) set to ``value`` (raw JSON text)."""
    copy = json.loads(json.dumps(message))
    *parents, last = path.split(".")
    node = copy
    for part in parents:
        node = node[int(part)] if part.isdigit() else node[part]
    node[int(last) if last.isdigit() else last] = "\0RAW\0"
    return json.dumps(copy).replace('"\\u0000RAW\\u0000"', value).encode()


# Every mismatch an outside agent found between code, schema and doc (issue 13), and their neighbours.
AGREEMENT = [
    ("v true", CMD, "v", "true", False),
    ("v 1.0: JSON Schema's const 1 equals 1.0", CMD, "v", "1.0", True),
    ("v 2", CMD, "v", "2", False),
    ('v "1"', CMD, "v", '"1"', False),
    ("tick 5.0: JSON Schema's integer", CMD, "tick", "5.0", True),
    ("tick 1e2", CMD, "tick", "1e2", True),
    ("tick 5.5", CMD, "tick", "5.5", False),
    ("tick -1", CMD, "tick", "-1", False),
    ("tick of 25 digits", CMD, "tick", "1" * 25, False),
    ("unknown field with a 25-digit integer is ignored", CMD, "extra", "1" * 25, True),
    ("unknown object field is ignored", CMD, "extra", '{"deep": [1, {"x": null}]}', True),
    ("negative plan_ms", CMD, "plan_ms", "-1", False),
    ("plan_ms 0", CMD, "plan_ms", "0", True),
    ("plan_ms a string", CMD, "plan_ms", '"x"', False),
    ("waypoint beyond 1e9", CMD, "waypoint", "[1e10, 0]", False),
    ("waypoint of three numbers", CMD, "waypoint", "[1, 2, 3]", False),
    ("waypoint with a bool", CMD, "waypoint", "[true, 0]", False),
    ("token of 129 characters", CMD, "token", json.dumps("x" * 129), False),
    ("state robot status outside its enum", STATE, "robots.0.status", '"flying"', False),
    ("state event kind outside its enum", STATE, "events.0.kind", '"teleport"', False),
    ("state event kind absent", STATE, "events.0.kind", '"absent"', True),
    ("state obstacle id with a trailing newline", STATE, "obstacles.0.id", '"1\\n"', False),
    ("state robot id with a slash", STATE, "robots.0.id", '"a/b"', False),
    ("state clearance null", STATE, "robots.0.clearance", "null", True),
    ("status outcome outside its enum", STATUS, "outcome", '"ended"', False),
    ("status outcome no_agents", STATUS, "outcome", '"no_agents"', True),
    ("status phase outside its enum", STATUS, "phase", '"paused"', False),
    (
        "debug map cell 1e-7 (> 0)",
        DEBUG,
        "map",
        '{"origin": [0, 0], "cell": 1e-7, "cells": 2, "values": [1, 2, 3, 4]}',
        True,
    ),
    ("debug map cell 0", DEBUG, "map", '{"origin": [0, 0], "cell": 0, "cells": 2, "values": [1, 2, 3, 4]}', False),
    ("debug map of 121 cells", DEBUG, "map", '{"origin": [0, 0], "cell": 1, "cells": 121, "values": []}', False),
    ("debug map without values", DEBUG, "map", '{"origin": [0, 0], "cell": 1, "cells": 2}', False),
    ("debug population of 1001 points", DEBUG, "population", json.dumps([[0, 0]] * 1001), False),
    ("debug population of 1000 points", DEBUG, "population", json.dumps([[0, 0]] * 1000), True),
    ("debug both population forms", DEBUG, "population_f32", '"AAAAAAAAAAA="', True),  # alone: fine
    ("debug trapped 1", DEBUG, "trapped", "1", False),
    ("debug fitness null", DEBUG, "fitness", "null", True),
]


@pytest.mark.parametrize("name, base, path, value, accepted", AGREEMENT, ids=[case[0] for case in AGREEMENT])
def test_the_decoder_and_the_schema_agree(name, base, path, value, accepted):
    payload = edit(base, path, value)
    kind = TYPES[base["type"]]
    assert decoder_accepts(payload, kind) == accepted, name
    assert schema_accepts(payload) == accepted, name


def test_both_population_forms_are_refused_by_schema_and_code():
    both = {**DEBUG, "population": [[0, 0]], "population_f32": pack_f32(np.zeros(2))}
    assert not schema_accepts(json.dumps(both).encode())
    with pytest.raises(ProtocolError, match="not both"):
        debug_data(decode(json.dumps(both).encode(), Debug), "a")


def test_messages_we_build_validate_against_their_schemas():
    obs = Observation(
        3,
        3.0,
        "r0",
        np.array([1.0, 2.0]),
        np.array([5.0, 5.0]),
        Sensed(("o",), np.array([[2.0, 2.0]]), np.array([0.5])),
    )
    for message in (
        sense_from_observation(obs, target_id="t", deadline=2.0),
        command(3, [1.1, 2.1], "tok", plan_ms=0.5),
        command(3, [1.1, 2.1], "tok"),
        Join(robot="r0", pid=12, agent="x"),
        Join(robot="r0"),
    ):
        assert schema_accepts(encode(message)), message


@pytest.mark.parametrize(
    "payload, reason",
    [
        (None, "empty payload"),
        (b"", "empty payload"),  # what Zenoh delivers for a put of no bytes
        (b'{"type": "cmd", "tick": 1, "waypoint": [0, 0], "token": "t"}', "missing required field `v`"),
        (b"x" * (MAX_PAYLOAD + 1), "exceeds the 65536-byte limit"),
        (b"\xff\xfe", "not UTF-8"),
        (b'{"v": 1, "type": "cmd", "x": "\xff"}', "not UTF-8"),  # even in a field that would be ignored
        (b"{", "not JSON"),
        (b"[1, 2]", "must be a JSON object"),
        (b'{"v": 2, "type": "cmd", "tick": 1, "waypoint": [0, 0], "token": "t"}', "protocol version 1 expected"),
        (b'{"v": 1, "type": "sense"}', "'cmd' expected"),
        (b'{"v": 1, "tick": 1, "waypoint": [0, 0], "token": "t"}', "missing required field `type`"),
        (b'{"v": 1, "type": "cmd", "waypoint": [0, 0], "token": "t"}', "missing required field `tick`"),
        (b'{"v": 1, "type": "cmd", "tick": "3", "waypoint": [0, 0], "token": "t"}', "Expected `integer`, got `str`"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [0], "token": "t"}', "length 2 - at `$.waypoint`"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [NaN, 0], "token": "t"}', "not JSON"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [1e999, 0], "token": "t"}', "out of range"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [1e300, 0], "token": "t"}', "at `$.waypoint[0]`"),
        (b'{"v": 1, "type": "cmd", "tick": 1, "waypoint": [0, 0]}', "missing required field `token`"),
        (b'{"v": 1, "type": "cmd", "tick": 99999999999999999999, "waypoint": [0, 0], "token": "t"}', "`$.tick`"),
        (b"[" * 5000 + b"]" * 5000, "must be a JSON object"),
        (b'{"x": ' + b"[" * 5000 + b"]" * 5000 + b"}", "not JSON"),  # nesting deeper than the parser allows
    ],
)
def test_hostile_commands_are_refused_with_a_reason(payload, reason):
    with pytest.raises(ProtocolError) as info:
        decode(payload, Cmd)
    assert reason in str(info.value)
    assert len(str(info.value)) <= 400  # a reason quotes at most a little of the bad input


def test_a_join_without_its_version_is_refused_and_messages_we_build_carry_it():
    # found by an agent written from docs/protocol.md alone: a join or cmd without "v" was accepted
    with pytest.raises(ProtocolError, match="missing required field `v`"):
        decode(b'{"type": "join", "robot": "r1"}', Join)
    assert json.loads(encode(Join(robot="r1")))["v"] == 1
    assert decode(encode(Join(robot="r1")), Join).robot == "r1"


def test_floats_round_trip_bit_for_bit():
    rng = np.random.default_rng(7)
    values = np.concatenate([rng.uniform(-50, 50, 20000), rng.normal(0, 1e-6, 20000), [0.1, 1 / 3, 2.0**-1074]])
    for chunk in np.array_split(values, 100):
        sense = Sense(
            tick=1,
            time=1.0,
            robot="a",
            position=(0.0, 0.0),
            target=None,
            target_id=None,
            obstacles=[],
            peers=[],
            deadline=None,
        )
        back = decode(encode(sense), Sense)
        assert back.position == (0.0, 0.0)
        state = json.dumps({**STATE, "robots": [{**STATE["robots"][0], "clearance": float(v)} for v in chunk]})
        decoded = decode(state.encode(), State)
        assert [r.clearance for r in decoded.robots] == chunk.tolist()
        out = decode(encode(decoded), State)
        assert np.array_equal([r.clearance for r in out.robots], chunk)


def test_a_decoded_message_encodes_back_to_the_same_message():
    for message in (CMD, STATE, STATUS, DEBUG):
        kind = TYPES[message["type"]]
        once = decode(json.dumps(message).encode(), kind)
        assert decode(encode(once), kind) == once


def test_join_ok_carries_the_catch_radius():
    assert "catch_radius" in SCHEMAS["join_ok"]["$defs"]["RobotConfig"]["required"]
    assert "catch_radius" in SCHEMAS["info"]["$defs"]["InfoRobot"]["required"]
    assert JoinOk in MESSAGE_TYPES


def test_debug_frames_round_trip_and_broken_framing_is_refused():
    frames = {"a": b'{"x":1}', "robot.2": b"", "c": bytes(range(256))}
    assert unpack_debug_frames(pack_debug_frames(frames)) == list(frames.items())
    assert unpack_debug_frames(b"") == []
    packed = pack_debug_frames({"a": b"12345"})
    for broken, reason in [
        (packed[:3], "truncated frame header"),
        (packed[:-1], "runs past the end"),
        (pack_debug_frames({"a b": b"1"}), "no valid robot id"),
        (b"\x02\x00\x01\x00\x00\x00\xff\xfe1", "no valid robot id"),
    ]:
        with pytest.raises(ProtocolError, match=reason):
            unpack_debug_frames(broken)


def test_debug_arrays_packed_or_plain_read_the_same_and_bad_packing_is_refused():
    population = np.array([[1.25, -2.5], [3.0, 4.125]])
    values = np.arange(9.0).reshape(3, 3)
    surface = json.loads(encode(map_surface([0.0, 0.0], 0.5, values)))
    packed = {**DEBUG, "robot": "r0", "population_f32": pack_f32(population), "map": surface}
    plain = {
        **DEBUG,
        "robot": "r0",
        "population": population.tolist(),
        "map": {"origin": [0.0, 0.0], "cell": 0.5, "cells": 3, "values": values.ravel().tolist()},
    }
    for message in (packed, plain):
        assert schema_accepts(json.dumps(message).encode())
        data = debug_data(decode(json.dumps(message).encode(), Debug), "r0")
        assert np.array_equal(data.population, population) and np.array_equal(data.map.values, values.ravel())
    nan = pack_f32(np.array([1.0, np.nan]))
    for broken, reason in [
        ({**packed, "population": [[1, 2]]}, "not both"),
        ({**packed, "robot": "r1"}, "the key is for 'r0'"),
        ({**packed, "population_f32": "***"}, "invalid message"),  # not base64: refused by the field's pattern
        ({**packed, "population_f32": pack_f32(np.zeros(3))[:-4] + "AAA="}, "float32 values expected"),
        ({**packed, "population_f32": nan}, "finite numbers"),
        ({**packed, "map": {**surface, "values_f32": pack_f32(np.zeros(8))}}, "9 float32 values expected"),
        ({**plain, "map": {**plain["map"], "values": [1.0, 2.0]}}, "must hold 9 numbers"),
    ]:
        with pytest.raises(ProtocolError, match=reason):
            debug_data(decode(json.dumps(broken).encode(), Debug), "r0")
