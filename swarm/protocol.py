"""The wire protocol: every key expression and message of a run, in one place. Documented in docs/protocol.md.

Pure: builds and checks JSON-ready dicts, never touches the network. Everything under ``swarm/<run_id>/``:

    join/<robot>      queryable (world)   agent asks to drive <robot>; reply: join_ok (config + token) or error
    alive/<robot>     liveliness (agent)  present while the agent's session lives
    world/alive       liveliness (world)  present while the world's session lives
    sense/<robot>     world → agent       what <robot> senses at a tick (only bodies within its sensor range)
    cmd/<robot>       agent → world       the waypoint for a tick, with the join token (attachment: its debug data)
    state             world → all         ground truth after each tick (attachment: the debug data of the tick)
    status            world → all         run phase: waiting / running / ended (with the outcome)
    errors/<robot>    world → all         every rejected input, with the reason (<robot> is "_" if unknown)
    debug/<robot>     agent → recorders   optional planning data (population, waypoint, map), when not attached
    info              queryable (world)   the run's fixed facts: bounds, dt, robots (radius, sensor range), …
    recorder/alive    liveliness          a recorder that the world waits for before its first tick

Payloads are UTF-8 JSON objects with ``"v": PROTOCOL_VERSION`` and ``"type"``; positions are ``[x, y]`` in
metres, times in seconds, ticks are integers counted from 0.
"""

from __future__ import annotations

import base64
import itertools
import json
import math
import struct
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from swarm.config import IDENTIFIER
from swarm.planning.observation import Observation, Sensed

__all__ = [
    "MAX_PAYLOAD",
    "PROTOCOL_VERSION",
    "Keys",
    "ProtocolError",
    "command_message",
    "debug_message",
    "decode",
    "encode",
    "error_message",
    "join_request",
    "map_surface",
    "observation_from_message",
    "pack_debug_frames",
    "packed_f32",
    "parse_command",
    "parse_debug",
    "parse_join_request",
    "sense_message",
    "unpack_debug_frames",
]

PROTOCOL_VERSION = 1
MAX_PAYLOAD = 64 * 1024  # bytes; larger inbound payloads are refused unread
UNKNOWN_ROBOT = "_"
MAX_COORDINATE = 1e9  # metres; a waypoint beyond this is garbage, not a destination


class ProtocolError(ValueError):
    """An inbound message that cannot be accepted; ``str()`` is the reason sent back on the errors key."""


def valid_id(text: str) -> bool:
    return isinstance(text, str) and bool(IDENTIFIER.match(text))


class Keys:
    """Key expressions of one run."""

    def __init__(self, run_id: str):
        if not valid_id(run_id):
            raise ValueError(f"run id {run_id!r} must be 1-64 letters, digits, '_', '-', '.'")
        self.run_id = run_id
        self.prefix = f"swarm/{run_id}"

    def join(self, robot: str) -> str:
        return f"{self.prefix}/join/{robot}"

    def alive(self, robot: str) -> str:
        return f"{self.prefix}/alive/{robot}"

    def sense(self, robot: str) -> str:
        return f"{self.prefix}/sense/{robot}"

    def cmd(self, robot: str) -> str:
        return f"{self.prefix}/cmd/{robot}"

    def errors(self, robot: str) -> str:
        return f"{self.prefix}/errors/{robot}"

    def debug(self, robot: str) -> str:
        return f"{self.prefix}/debug/{robot}"

    @property
    def info(self) -> str:
        return f"{self.prefix}/info"

    @property
    def recorder_alive(self) -> str:
        return f"{self.prefix}/recorder/alive"

    @property
    def world_alive(self) -> str:
        return f"{self.prefix}/world/alive"

    @property
    def state(self) -> str:
        return f"{self.prefix}/state"

    @property
    def status(self) -> str:
        return f"{self.prefix}/status"

    # wildcards the world and recorders subscribe to
    @property
    def all_join(self) -> str:
        return f"{self.prefix}/join/*"

    @property
    def all_alive(self) -> str:
        return f"{self.prefix}/alive/*"

    @property
    def all_cmd(self) -> str:
        return f"{self.prefix}/cmd/*"

    @property
    def all_errors(self) -> str:
        return f"{self.prefix}/errors/*"

    @property
    def all_debug(self) -> str:
        return f"{self.prefix}/debug/*"

    def robot_of(self, key: str) -> str:
        """The last chunk of a per-robot key (``cmd/<robot>``), or ``"_"`` if it is not a valid id."""
        tail = str(key).rsplit("/", 1)[-1]
        return tail if valid_id(tail) else UNKNOWN_ROBOT


# -- encoding ----------------------------------------------------------------------------------------------------


def encode(message: Mapping[str, Any]) -> bytes:
    """Compact JSON; floats are written with repr precision, so they round-trip bit for bit."""
    return json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")


def _reject_constant(name: str) -> float:
    raise ProtocolError(f"{name} is not a number")


def _bounded_int(text: str) -> int:
    # an integer beyond float range would raise OverflowError wherever it is used as a number
    if len(text) > 19:
        raise ProtocolError(f"an integer of {len(text)} digits is out of range")
    return int(text)


def too_large(size: int, what: str = "payload") -> str:
    """The reason an inbound payload (or attachment) of ``size`` bytes over MAX_PAYLOAD is refused."""
    return f"{what} of {size} bytes exceeds the {MAX_PAYLOAD}-byte limit"


def decode(payload: bytes | bytearray | memoryview | None, expected_type: str | None = None) -> dict[str, Any]:
    """Parse an inbound payload: size, UTF-8, JSON object, protocol version, and message type."""
    if payload is None:
        raise ProtocolError("empty payload")
    data = bytes(payload)
    if len(data) > MAX_PAYLOAD:
        raise ProtocolError(too_large(len(data)))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(f"payload is not UTF-8 (byte {exc.start})") from None
    try:
        message = json.loads(text, parse_constant=_reject_constant, parse_int=_bounded_int)
    except ProtocolError:
        raise
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ProtocolError(f"payload is not JSON: {str(exc)[:80]}") from None
    if not isinstance(message, dict):
        raise ProtocolError(f"payload must be a JSON object, got {type(message).__name__}")
    version = message.get("v")
    if version != PROTOCOL_VERSION:
        raise ProtocolError(f"field 'v': protocol version {PROTOCOL_VERSION} expected, got {str(version)[:20]}")
    if expected_type is not None and message.get("type") != expected_type:
        raise ProtocolError(f"field 'type': {expected_type!r} expected, got {str(message.get('type'))[:40]!r}")
    return message


def _field(message: Mapping[str, Any], name: str) -> Any:
    if name not in message:
        raise ProtocolError(f"field {name!r} is missing")
    return message[name]


def _int(message: Mapping[str, Any], name: str) -> int:
    value = _field(message, name)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ProtocolError(f"field {name!r} must be an integer, got {type(value).__name__}")
    if not -(2**62) < value < 2**62:
        raise ProtocolError(f"field {name!r} is out of range")
    return value


def _point(value: Any, name: str) -> tuple[float, float]:
    if not isinstance(value, list) or len(value) != 2:
        raise ProtocolError(f"field {name!r} must be [x, y]")
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ProtocolError(f"field {name!r} must hold two numbers")
        v = float(v)
        if not math.isfinite(v) or abs(v) > MAX_COORDINATE:
            raise ProtocolError(f"field {name!r} must hold finite numbers below {MAX_COORDINATE:g} in size")
        out.append(v)
    return out[0], out[1]


def _string(message: Mapping[str, Any], name: str, limit: int = 128) -> str:
    value = _field(message, name)
    if not isinstance(value, str) or len(value) > limit:
        raise ProtocolError(f"field {name!r} must be a string of at most {limit} characters")
    return value


# -- join --------------------------------------------------------------------------------------------------------


def join_request(robot: str, pid: int, agent: str) -> dict[str, Any]:
    return {"v": PROTOCOL_VERSION, "type": "join", "robot": robot, "pid": pid, "agent": agent}


def parse_join_request(payload: bytes | None, robot_from_key: str) -> dict[str, Any]:
    message = decode(payload, "join")
    robot = _string(message, "robot", 64)
    if robot != robot_from_key:
        raise ProtocolError(f"field 'robot' is {robot!r} but the key names {robot_from_key!r}")
    pid = message.get("pid")
    if pid is not None and (isinstance(pid, bool) or not isinstance(pid, int) or pid < 0):
        raise ProtocolError("field 'pid' must be a non-negative integer")
    agent = message.get("agent", "")
    if not isinstance(agent, str) or len(agent) > 128:
        raise ProtocolError("field 'agent' must be a string of at most 128 characters")
    return {"robot": robot, "pid": pid, "agent": agent}


# -- per-tick messages -------------------------------------------------------------------------------------------


def _bodies(sensed: Sensed) -> list[dict[str, Any]]:
    return [
        {"id": body_id, "position": [float(p[0]), float(p[1])], "radius": float(r)}
        for body_id, p, r in zip(sensed.ids, sensed.positions, sensed.radii)
    ]


def sense_message(observation: Observation, *, target_id: str | None, deadline: float | None) -> dict[str, Any]:
    return {
        "v": PROTOCOL_VERSION,
        "type": "sense",
        "tick": observation.tick,
        "time": observation.time,
        "robot": observation.robot_id,
        "position": [float(observation.position[0]), float(observation.position[1])],
        "target": None if observation.target is None else [float(observation.target[0]), float(observation.target[1])],
        "target_id": target_id,
        "obstacles": _bodies(observation.obstacles),
        "peers": _bodies(observation.peers),
        "deadline": deadline,
    }


def _sensed(items: Any, name: str) -> Sensed:
    if not isinstance(items, list):
        raise ProtocolError(f"field {name!r} must be a list")
    ids, positions, radii = [], [], []
    for k, item in enumerate(items):
        if not isinstance(item, dict):
            raise ProtocolError(f"field {name}[{k}] must be an object")
        ids.append(_string(item, "id", 64))
        positions.append(_point(_field(item, "position"), f"{name}[{k}].position"))
        radius = _field(item, "radius")
        if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not radius >= 0:
            raise ProtocolError(f"field {name}[{k}].radius must be a number >= 0")
        radii.append(float(radius))
    return Sensed(tuple(ids), np.array(positions, dtype=float).reshape(-1, 2), np.array(radii, dtype=float))


def observation_from_message(message: Mapping[str, Any]) -> Observation:
    target = message.get("target")
    time_value = _field(message, "time")
    if isinstance(time_value, bool) or not isinstance(time_value, (int, float)):
        raise ProtocolError("field 'time' must be a number")
    return Observation(
        tick=_int(message, "tick"),
        time=float(time_value),
        robot_id=_string(message, "robot", 64),
        position=np.array(_point(_field(message, "position"), "position")),
        target=None if target is None else np.array(_point(target, "target")),
        obstacles=_sensed(message.get("obstacles", []), "obstacles"),
        peers=_sensed(message.get("peers", []), "peers"),
    )


def command_message(
    tick: int, waypoint: Sequence[float], token: str, *, plan_ms: float | None = None
) -> dict[str, Any]:
    message = {
        "v": PROTOCOL_VERSION,
        "type": "cmd",
        "tick": int(tick),
        "waypoint": [float(waypoint[0]), float(waypoint[1])],
        "token": token,
    }
    if plan_ms is not None:
        message["plan_ms"] = float(plan_ms)
    return message


def parse_command(payload: bytes | None) -> dict[str, Any]:
    """Check a command's shape (the world checks token, tick and robot state)."""
    message = decode(payload, "cmd")
    command = {
        "tick": _int(message, "tick"),
        "waypoint": _point(_field(message, "waypoint"), "waypoint"),
        "token": _string(message, "token", 128),
    }
    plan_ms = message.get("plan_ms")
    if (
        plan_ms is not None
        and not isinstance(plan_ms, bool)
        and isinstance(plan_ms, (int, float))
        and math.isfinite(plan_ms)
    ):
        command["plan_ms"] = float(plan_ms)
    return command


def error_message(reason: str, *, robot: str, key: str, tick: int | None, severity: str = "error") -> dict[str, Any]:
    return {
        "v": PROTOCOL_VERSION,
        "type": "error",
        "severity": severity,
        "robot": robot,
        "key": key,
        "tick": tick,
        "reason": reason,
    }


def map_grid(centre: Sequence[float], half_width: float, cells: int) -> tuple[np.ndarray, list[float], float]:
    """The (cells, cells, 2) grid of points a ``debug`` map covers, its origin (lower-left) and cell size."""
    cell = 2 * half_width / (cells - 1)
    origin = [float(centre[0]) - half_width, float(centre[1]) - half_width]
    axis = np.arange(cells) * cell
    gx, gy = np.meshgrid(origin[0] + axis, origin[1] + axis, indexing="xy")
    return np.stack([gx, gy], axis=-1), origin, cell


def debug_message(
    observation: Observation, plan: Any, plan_ms: float, surface: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Planning data of one tick, for recorders: the final SOMA population, the waypoint, its fitness, and (every
    few ticks) the robot's own imaginary map (``map_surface``). Arrays go packed (``population_f32``): writing 80
    floats as JSON text cost an agent ~45 µs a tick, more than a tenth of its plan (measured); packed, ~2 µs."""
    message = {
        "v": PROTOCOL_VERSION,
        "type": "debug",
        "tick": observation.tick,
        "robot": observation.robot_id,
        "position": [float(observation.position[0]), float(observation.position[1])],
        "waypoint": [float(plan.waypoint[0]), float(plan.waypoint[1])],
        "fitness": float(plan.fitness) if math.isfinite(plan.fitness) else None,
        "trapped": bool(plan.trapped),
        "population_f32": packed_f32(np.zeros((0, 2)) if plan.population is None else plan.population),
        "plan_ms": float(plan_ms),
    }
    if surface is not None:
        message["map"] = surface
    return message


def map_surface(origin: Sequence[float], cell: float, values: np.ndarray) -> dict[str, Any]:
    """The ``map`` of a debug message: an n × n grid of fitness values (row-major from the lower-left, x fastest)."""
    return {
        "origin": [float(origin[0]), float(origin[1])],
        "cell": float(cell),
        "cells": int(values.shape[0]),
        "values_f32": packed_f32(values),
    }


def packed_f32(values: Any) -> str:
    """Numbers as base64 (RFC 4648, with padding) of little-endian float32, in C order."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f4").tobytes()).decode("ascii")


def _unpacked_f32(value: Any, name: str, count: int | None = None, limit: int | None = None) -> np.ndarray:
    if not isinstance(value, str) or len(value) > 4 * MAX_PAYLOAD:
        raise ProtocolError(f"field {name!r} must be a base64 string")
    try:
        data = base64.b64decode(value, validate=True)
    except ValueError:  # binascii.Error
        raise ProtocolError(f"field {name!r} is not valid base64") from None
    if len(data) % 4 or (count is not None and len(data) != 4 * count) or (limit is not None and len(data) > 4 * limit):
        expected = f"{count} float32 values" if count is not None else f"at most {limit} float32 values"
        raise ProtocolError(f"field {name!r} holds {len(data)} bytes: {expected} expected")
    numbers = np.frombuffer(data, dtype="<f4").astype(float)
    if not np.isfinite(numbers).all() or (np.abs(numbers) > MAX_COORDINATE).any():
        raise ProtocolError(f"field {name!r} must hold finite numbers below {MAX_COORDINATE:g} in size")
    return numbers


def _one_of(message: Mapping[str, Any], plain: str, packed: str, prefix: str = "") -> tuple[Any, Any]:
    if plain in message and packed in message:
        raise ProtocolError(f"give {prefix}{plain} or {prefix}{packed}, not both")
    return message.get(plain), message.get(packed)


# -- debug data riding on cmd and state (no extra message per robot and tick) -----------------------------------
#
# An agent attaches its ``debug`` message (the JSON bytes) to its ``cmd`` as the Zenoh attachment. The world does not
# read it: it keeps the attachment of each accepted command and puts them all, framed, as the attachment of the
# next ``state``. A frame is ``<u16 LE: length of the robot id><u32 LE: length of the payload><robot id, UTF-8>
# <payload>``; frames follow each other with nothing in between. Measured on 5 robots x 200 ticks: a separate debug
# message per robot and tick, routed through the world, cost each agent ~0.04 CPU-s (attached: none measurable) and
# the run 9-19 points more wall-time overhead.

_FRAME = struct.Struct("<HI")


def pack_debug_frames(frames: Mapping[str, bytes]) -> bytes:
    """The attachment of a ``state``: each robot's debug payload, framed (robot ids are the world's, from the keys)."""
    parts = []
    for robot, payload in frames.items():
        name = robot.encode("utf-8")
        parts += [_FRAME.pack(len(name), len(payload)), name, payload]
    return b"".join(parts)


def unpack_debug_frames(data: bytes) -> list[tuple[str, bytes]]:
    """The frames of a ``state``'s attachment as (robot id, debug payload); ProtocolError if the framing is broken."""
    frames, offset, end = [], 0, len(data)
    while offset < end:
        if end - offset < _FRAME.size:
            raise ProtocolError(f"debug attachment: truncated frame header at byte {offset}")
        name_length, payload_length = _FRAME.unpack_from(data, offset)
        start = offset + _FRAME.size
        offset = start + name_length + payload_length
        if offset > end:
            raise ProtocolError(f"debug attachment: the frame at byte {start - _FRAME.size} runs past the end")
        try:
            robot = data[start : start + name_length].decode("utf-8")
        except UnicodeDecodeError:
            robot = ""
        if not valid_id(robot):
            raise ProtocolError(f"debug attachment: the frame at byte {start - _FRAME.size} has no valid robot id")
        frames.append((robot, data[start + name_length : offset]))
    return frames


MAX_POPULATION = 1000  # points a debug message may carry
MAX_MAP_CELLS = 120  # per side: 120² values fit the payload limit


def _number(value: Any, name: str, *, minimum: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ProtocolError(f"field {name!r} must be a finite number")
    if minimum is not None and value < minimum:
        raise ProtocolError(f"field {name!r} must be at least {minimum:g}")
    return float(value)


_NUMBER_TYPES = frozenset((int, float))  # by exact type: bool is not a number here


def _points(value: Any, name: str, limit: int) -> np.ndarray:
    """A list of at most ``limit`` [x, y] points as an (n, 2) array. The checks run in C (the set of item types,
    numpy's shape): a recorder checks a whole SOMA population per robot and tick."""
    if not isinstance(value, list) or len(value) > limit:
        raise ProtocolError(f"field {name!r} must be a list of at most {limit} points")
    try:
        # a string or an object as a point iterates to str items; a number as a point raises TypeError
        types = set(map(type, itertools.chain.from_iterable(value)))
        points = np.array(value, dtype=float).reshape(len(value), 2) if types <= _NUMBER_TYPES else None
    except (TypeError, ValueError):  # ragged, or not (n, 2)
        points = None
    if points is None:
        raise ProtocolError(f"field {name!r} must hold [x, y] pairs of numbers")
    if not np.isfinite(points).all() or (np.abs(points) > MAX_COORDINATE).any():
        raise ProtocolError(f"field {name!r} must hold finite numbers below {MAX_COORDINATE:g} in size")
    return points


def _numbers(value: Any, name: str, count: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != count or not set(map(type, value)) <= _NUMBER_TYPES:
        raise ProtocolError(f"field {name!r} must hold {count} numbers")
    numbers = np.array(value, dtype=float)
    if not np.isfinite(numbers).all():
        raise ProtocolError(f"field {name!r} must hold finite numbers")
    return numbers


def parse_debug(payload: bytes | None, robot_from_key: str) -> dict[str, Any]:
    """A ``debug`` message checked field by field (it may come from any agent): the normalised message, with
    ``population`` an (n, 2) array and ``map.values`` a flat array."""
    message = decode(payload, "debug")
    robot = _string(message, "robot", 64)
    if robot != robot_from_key:
        raise ProtocolError(f"field 'robot' is {robot[:64]!r} but the key is for {robot_from_key!r}")
    tick = _int(message, "tick")
    if tick < 0:
        raise ProtocolError("field 'tick' must not be negative")
    out: dict[str, Any] = {
        "type": "debug",
        "robot": robot,
        "tick": tick,
        "position": _point(_field(message, "position"), "position"),
        "waypoint": _point(_field(message, "waypoint"), "waypoint"),
        "plan_ms": _number(_field(message, "plan_ms"), "plan_ms", minimum=0.0),
        "trapped": message.get("trapped", False) is True,
        "fitness": None if message.get("fitness") is None else _number(message["fitness"], "fitness"),
    }
    plain, packed = _one_of(message, "population", "population_f32")
    if packed is not None:
        out["population"] = _unpacked_f32(packed, "population_f32", limit=2 * MAX_POPULATION).reshape(-1, 2)
    else:
        out["population"] = _points(plain or [], "population", MAX_POPULATION)
    surface = message.get("map")
    if surface is not None:
        if not isinstance(surface, dict):
            raise ProtocolError("field 'map' must be an object")
        cells = _int(surface, "cells")
        if not 2 <= cells <= MAX_MAP_CELLS:
            raise ProtocolError(f"field 'map.cells' must be between 2 and {MAX_MAP_CELLS}")
        plain, packed = _one_of(surface, "values", "values_f32", "map.")
        if plain is None and packed is None:
            raise ProtocolError("field 'map.values' (or 'map.values_f32') is missing")
        values = (
            _unpacked_f32(packed, "map.values_f32", count=cells * cells)
            if packed is not None
            else _numbers(plain, "map.values", cells * cells)
        )
        out["map"] = {
            "origin": _point(_field(surface, "origin"), "map.origin"),
            "cells": cells,
            "cell": _number(_field(surface, "cell"), "map.cell", minimum=1e-6),
            "values": values,
        }
    return out


def _items(message: Mapping[str, Any], name: str, limit: int = 10_000) -> list[dict[str, Any]]:
    value = _field(message, name)
    if not isinstance(value, list) or len(value) > limit or not all(isinstance(v, dict) for v in value):
        raise ProtocolError(f"field {name!r} must be a list of objects")
    return value


def _optional_number(entry: Mapping[str, Any], name: str) -> float | None:
    return None if entry.get(name) is None else _number(entry[name], name)


def parse_state(payload: bytes | None) -> dict[str, Any]:
    """A ``state`` message checked field by field (what a recorder draws must be numbers): the normalised message."""
    message = decode(payload, "state")
    tick = _int(message, "tick")
    robots = [
        {
            "id": _string(r, "id", 64),
            "position": _point(_field(r, "position"), "robots.position"),
            "radius": _number(_field(r, "radius"), "robots.radius", minimum=0.0),
            "status": _string(r, "status", 16),
            "clearance": _optional_number(r, "clearance"),
            "target_distance": _optional_number(r, "target_distance"),
        }
        for r in _items(message, "robots")
    ]
    obstacles = []
    for o in _items(message, "obstacles"):
        detected_by = o.get("detected_by", [])
        if not isinstance(detected_by, list) or not all(isinstance(d, str) for d in detected_by):
            raise ProtocolError("field 'obstacles.detected_by' must be a list of robot ids")
        obstacles.append(
            {
                "id": _string(o, "id", 64),
                "position": _point(_field(o, "position"), "obstacles.position"),
                "radius": _number(_field(o, "radius"), "obstacles.radius", minimum=0.0),
                "detected_by": detected_by,
            }
        )
    targets = [
        {
            "id": _string(t, "id", 64),
            "position": _point(_field(t, "position"), "targets.position"),
            "caught": t.get("caught") is True,
        }
        for t in _items(message, "targets")
    ]
    events = [
        {
            "kind": _string(e, "kind", 32),
            "robot": _string(e, "robot", 64),
            "other": str(e.get("other", ""))[:128],
            "detail": str(e.get("detail", ""))[:256],
        }
        for e in _items(message, "events")
    ]
    return {
        "type": "state",
        "tick": tick,
        "time": message.get("time"),
        "robots": robots,
        "obstacles": obstacles,
        "targets": targets,
        "events": events,
    }


# -- JSON Schemas (draft 2020-12) of every message; docs/schemas/*.schema.json are generated from these ----------

_POINT = {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2, "description": "[x, y] in metres"}
_ID = {"type": "string", "pattern": r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$"}
_PACKED = {
    "type": "string",
    "contentEncoding": "base64",
    "pattern": "^[A-Za-z0-9+/]*={0,2}$",
    "title": "base64 (RFC 4648, padded) of little-endian float32 numbers",
}
_BODY = {
    "type": "object",
    "required": ["id", "position", "radius"],
    "properties": {"id": _ID, "position": _POINT, "radius": {"type": "number", "minimum": 0}},
}


def _message(
    kind: str, description: str, required: list[str], properties: dict[str, Any], **rules: Any
) -> dict[str, Any]:
    return {
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "$id": f"swarm-protocol-v{PROTOCOL_VERSION}/{kind}",
        "title": kind,
        "description": description,
        "type": "object",
        "required": ["v", "type", *required],
        "properties": {"v": {"const": PROTOCOL_VERSION}, "type": {"const": kind}, **properties},
        **rules,
    }


SCHEMAS: dict[str, dict[str, Any]] = {
    "join": _message(
        "join",
        "agent -> world: the payload of a get on swarm/<run>/join/<robot>",
        ["robot"],
        {
            "robot": _ID,
            "pid": {"type": ["integer", "null"], "minimum": 0},
            "agent": {"type": "string", "maxLength": 128},
        },
    ),
    "join_ok": _message(
        "join_ok",
        "world -> agent: the reply to a join",
        [
            "run_id",
            "token",
            "seed",
            "tick",
            "dt",
            "bounds",
            "max_ticks",
            "mode",
            "step_timeout",
            "tick_period",
            "robot",
        ],
        {
            "run_id": _ID,
            "token": {"type": "string"},
            "seed": {"type": "integer", "minimum": 0},
            "tick": {"type": "integer", "minimum": 0},
            "dt": {"type": "number", "exclusiveMinimum": 0},
            "bounds": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
            "max_ticks": {"type": "integer", "minimum": 1},
            "mode": {"enum": ["lockstep", "realtime"]},
            "step_timeout": {"type": "number"},
            "tick_period": {"type": "number"},
            "robot": {
                "type": "object",
                "required": ["id", "start", "radius", "sensor_range", "moving_step", "target", "planner"],
                "properties": {
                    "id": _ID,
                    "start": _POINT,
                    "radius": {"type": "number", "exclusiveMinimum": 0},
                    "sensor_range": {"type": "number", "minimum": 0},
                    "moving_step": {"type": "number", "exclusiveMinimum": 0},
                    "target": {"type": ["string", "null"]},
                    "planner": {"type": "object", "required": ["name"], "properties": {"name": {"type": "string"}}},
                },
            },
        },
    ),
    "sense": _message(
        "sense",
        "world -> agent on swarm/<run>/sense/<robot>: what the robot senses at a tick",
        ["tick", "time", "robot", "position", "target", "obstacles", "peers", "deadline"],
        {
            "tick": {"type": "integer", "minimum": 0},
            "time": {"type": "number", "minimum": 0},
            "robot": _ID,
            "position": _POINT,
            "target": {"anyOf": [_POINT, {"type": "null"}]},
            "target_id": {"type": ["string", "null"]},
            "obstacles": {"type": "array", "items": _BODY},
            "peers": {"type": "array", "items": _BODY},
            "deadline": {"type": ["number", "null"]},
        },
    ),
    "cmd": _message(
        "cmd",
        "agent -> world on swarm/<run>/cmd/<robot>: the waypoint for a tick",
        ["tick", "waypoint", "token"],
        {
            "tick": {"type": "integer", "minimum": 0},
            "waypoint": _POINT,
            "token": {"type": "string", "maxLength": 128},
            "plan_ms": {"type": "number", "minimum": 0},
        },
    ),
    "state": _message(
        "state",
        "world -> anyone on swarm/<run>/state: ground truth after a tick",
        ["tick", "time", "robots", "obstacles", "targets", "events"],
        {
            "tick": {"type": "integer", "minimum": 0},
            "time": {"type": "number"},
            "robots": {
                "type": "array",
                "items": {
                    "type": "object",
                    "required": ["id", "position", "radius", "status"],
                    "properties": {
                        "id": _ID,
                        "position": _POINT,
                        "radius": {"type": "number"},
                        "status": {"enum": ["active", "caught", "done", "lost", "absent"]},
                        "clearance": {"type": ["number", "null"]},
                        "target_distance": {"type": ["number", "null"]},
                    },
                },
            },
            "obstacles": {
                "type": "array",
                "items": {
                    "type": "object",
                    "required": ["id", "position", "radius", "detected_by"],
                    "properties": {
                        "id": _ID,
                        "position": _POINT,
                        "radius": {"type": "number"},
                        "detected_by": {"type": "array", "items": _ID},
                    },
                },
            },
            "targets": {
                "type": "array",
                "items": {
                    "type": "object",
                    "required": ["id", "position", "caught"],
                    "properties": {"id": _ID, "position": _POINT, "caught": {"type": "boolean"}},
                },
            },
            "events": {
                "type": "array",
                "items": {
                    "type": "object",
                    "required": ["kind", "robot"],
                    "properties": {
                        "kind": {"enum": ["detect", "collision", "catch", "hold", "lost", "rejoin", "absent"]},
                        "robot": _ID,
                        "other": {"type": "string"},
                        "detail": {"type": "string"},
                    },
                },
            },
        },
    ),
    "status": _message(
        "status",
        "world -> anyone on swarm/<run>/status",
        ["phase", "tick", "max_ticks", "joined", "robots"],
        {
            "phase": {"enum": ["waiting", "running", "ended"]},
            "tick": {"type": "integer", "minimum": 0},
            "max_ticks": {"type": "integer"},
            "joined": {"type": "array", "items": _ID},
            "robots": {"type": "array", "items": _ID},
            "outcome": {
                "type": ["string", "null"],
                "enum": ["caught", "timeout", "no_agents", "incomplete", "interrupted", "error", "ended", None],
            },
        },
    ),
    "error": _message(
        "error",
        "world -> anyone on swarm/<run>/errors/<robot>: why an input was rejected",
        ["severity", "robot", "key", "tick", "reason"],
        {
            "severity": {"enum": ["error", "warning"]},
            "robot": {"type": "string"},
            "key": {"type": "string"},
            "tick": {"type": ["integer", "null"]},
            "reason": {"type": "string"},
        },
    ),
    "info": _message(
        "info",
        "world -> anyone: reply to a get on swarm/<run>/info",
        ["run_id", "scenario", "seed", "dt", "bounds", "max_ticks", "mode", "robots", "obstacles", "targets"],
        {
            "run_id": _ID,
            "scenario": {"type": "string"},
            "seed": {"type": "integer"},
            "dt": {"type": "number"},
            "bounds": {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4},
            "max_ticks": {"type": "integer"},
            "mode": {"enum": ["lockstep", "realtime"]},
            "robots": {
                "type": "array",
                "items": {"type": "object", "required": ["id", "start", "radius", "sensor_range", "moving_step"]},
            },
            "obstacles": {"type": "array", "items": {"type": "object", "required": ["id", "radius"]}},
            "targets": {"type": "array", "items": {"type": "object", "required": ["id"]}},
        },
    ),
    "debug": _message(
        "debug",
        "agent -> recorders, attached to its cmd or on swarm/<run>/debug/<robot>: planning data of a tick",
        ["tick", "robot", "position", "waypoint", "plan_ms"],
        {
            "tick": {"type": "integer", "minimum": 0},
            "robot": _ID,
            "position": _POINT,
            "waypoint": _POINT,
            "fitness": {"type": ["number", "null"]},
            "trapped": {"type": "boolean"},
            "population": {"type": "array", "items": _POINT},
            "population_f32": _PACKED | {"description": "instead of population: x0, y0, x1, y1, ... packed"},
            "plan_ms": {"type": "number"},
            "map": {
                "type": "object",
                "required": ["origin", "cell", "cells"],
                "properties": {
                    "origin": _POINT,
                    "cell": {"type": "number", "exclusiveMinimum": 0},
                    "cells": {"type": "integer", "minimum": 2},
                    "values": {"type": "array", "items": {"type": "number"}},
                    "values_f32": _PACKED | {"description": "instead of values: the cells² values packed"},
                },
                "oneOf": [{"required": ["values"]}, {"required": ["values_f32"]}],
            },
        },
        **{"not": {"required": ["population", "population_f32"]}},
    ),
}


def write_schemas(directory: str) -> list[str]:
    """Write docs/schemas/<type>.schema.json (``python -m swarm.protocol docs/schemas``)."""
    from pathlib import Path

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for kind, schema in SCHEMAS.items():
        path = out / f"{kind}.schema.json"
        path.write_text(json.dumps(schema, indent=2) + "\n", encoding="utf-8")
        written.append(str(path))
    return written


if __name__ == "__main__":
    import sys

    for written in write_schemas(sys.argv[1] if len(sys.argv) > 1 else "docs/schemas"):
        print(written)
