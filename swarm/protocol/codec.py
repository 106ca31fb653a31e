"""Bytes on the wire <-> the messages of :mod:`swarm.protocol.messages`: size limit, UTF-8, JSON, every field's
type and range, and the two binary forms (packed float32 arrays, and the debug frames a ``state`` carries)."""

from __future__ import annotations

import base64
import struct
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

import msgspec
import numpy as np

from swarm.protocol.keys import valid_id
from swarm.protocol.messages import MAX_COORDINATE, Info, Integer, Message, Sense, State, Status, Version

__all__ = [
    "MAX_PAYLOAD",
    "MAX_WORLD_PAYLOAD",
    "ProtocolError",
    "decode",
    "encode",
    "pack_debug_frames",
    "pack_f32",
    "size_limit",
    "too_large",
    "unpack_debug_frames",
    "unpack_f32",
    "unpack_ranges",
]

MAX_PAYLOAD = 64 * 1024  # bytes; a larger payload from an agent (join, cmd, debug) is refused unread
MAX_WORLD_PAYLOAD = 16 * 1024 * 1024  # bytes; what the world sends grows with the swarm (a 1000-robot state)
MAX_REASON = 300  # characters of a validator's message kept in a reason (it quotes the bad value whole)

M = TypeVar("M", bound=Message)


class ProtocolError(ValueError):
    """An inbound message that cannot be accepted; ``str()`` is the reason sent back on the errors key."""


def _integer(kind: type, value: Any) -> Integer:
    """msgspec's hook for :class:`Integer` fields: an integral number in range, as JSON Schema's ``integer``."""
    if not (isinstance(kind, type) and issubclass(kind, Integer)):
        raise NotImplementedError(kind)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TypeError(f"Expected `integer`, got `{type(value).__name__}`")
    if isinstance(value, float) and not value.is_integer():
        raise ValueError(f"Expected `integer`, got {value!r}")
    number = int(value)
    if not kind.minimum <= number <= kind.maximum:
        if kind is Version:
            raise ValueError(f"protocol version {kind.minimum} expected, got {number}")
        raise ValueError(f"Expected `integer` in [{kind.minimum}, {kind.maximum}], got {number}")
    return kind(number)


def _plain(value: Any) -> Any:
    if isinstance(value, int):  # an Integer decoded from the wire and sent on again
        return int(value)
    raise NotImplementedError(type(value))


class _Unsent(Message, tag="-"):
    """A message type nobody sends: decoding ``Union[T, _Unsent]`` instead of ``T`` makes the "type" tag required
    (msgspec accepts a lone tagged type without its tag)."""


_DECODERS: dict[type, msgspec.json.Decoder] = {}  # built on first use: a process needs only a few of them


def _decoder(kind: type[Message]) -> msgspec.json.Decoder:
    decoder = _DECODERS.get(kind)
    if decoder is None:
        decoder = _DECODERS[kind] = msgspec.json.Decoder(typing.Union[kind, _Unsent], dec_hook=_integer)  # noqa: UP007
    return decoder


_ENCODER = msgspec.json.Encoder(enc_hook=_plain)


_WORLD_SENT = (Sense, State, Status, Info)


def size_limit(kind: type[Message]) -> int:
    """The largest payload accepted for a message type."""
    return MAX_WORLD_PAYLOAD if kind in _WORLD_SENT else MAX_PAYLOAD


def too_large(size: int, what: str = "payload", limit: int = MAX_PAYLOAD) -> str:
    """The reason an inbound payload (or attachment) of ``size`` bytes over ``limit`` is refused."""
    return f"{what} of {size} bytes exceeds the {limit}-byte limit"


def encode(message: Message) -> bytes:
    """Compact JSON; floats are written in their shortest form that reads back to the same bits."""
    return _ENCODER.encode(message)


def decode(payload: bytes | bytearray | memoryview | None, expected: type[M]) -> M:
    """An inbound payload as message type ``expected``, or ProtocolError with the reason: too large, not UTF-8,
    not JSON, not an object, a field missing, of the wrong type or out of range, or another message type."""
    if not payload:  # None, or no bytes at all (Zenoh delivers an empty put as b"")
        raise ProtocolError("empty payload")
    limit = size_limit(expected)
    if len(payload) > limit:
        raise ProtocolError(too_large(len(payload), limit=limit))
    data = bytes(payload)
    try:
        data.decode("utf-8")  # msgspec checks only the strings it reads, not those of fields it skips
    except UnicodeDecodeError as exc:
        raise ProtocolError(f"payload is not UTF-8 (byte {exc.start})") from None
    try:
        message = _decoder(expected).decode(data)
    except msgspec.ValidationError as exc:
        text = str(exc)
        if text.startswith("Expected `object`"):
            raise ProtocolError(f"payload must be a JSON object ({text[:MAX_REASON]})") from None
        if text.endswith("- at `$.type`"):
            raise ProtocolError(f"field 'type': {expected.__struct_config__.tag!r} expected ({text[:80]})") from None
        raise ProtocolError(f"invalid message: {text[:MAX_REASON]}") from None
    except (msgspec.DecodeError, RecursionError) as exc:
        raise ProtocolError(f"payload is not JSON: {str(exc)[:MAX_REASON]}") from None
    if type(message) is not expected:  # the unsent type
        raise ProtocolError(f"field 'type': {expected.__struct_config__.tag!r} expected")
    # ``v`` has a default for the messages we build; one read from the wire holds a Version (made by _integer),
    # one that left it out holds the default, a plain int
    if type(message.v) is not Version:
        raise ProtocolError("invalid message: Object missing required field `v`")
    return message


def pack_f32(values: Any) -> str:
    """Numbers as base64 (RFC 4648, padded) of little-endian float32, in C order."""
    return base64.b64encode(np.ascontiguousarray(values, dtype="<f4").tobytes()).decode("ascii")


def unpack_ranges(text: str, name: str, *, limit: int) -> np.ndarray:
    """A packed scan as float32: at most ``limit`` ranges, each >= 0 or +inf (no return), never NaN."""
    try:
        data = base64.b64decode(text, validate=True)
    except ValueError:  # binascii.Error
        raise ProtocolError(f"field {name!r} is not valid base64") from None
    if len(data) % 4 or len(data) > 4 * limit:
        raise ProtocolError(f"field {name!r} holds {len(data)} bytes: at most {limit} float32 values expected")
    ranges = np.frombuffer(data, dtype="<f4").astype(np.float32)
    if np.isnan(ranges).any() or (ranges < 0).any():
        raise ProtocolError(f"field {name!r}: every range must be >= 0 or +inf (no return)")
    return ranges


def unpack_f32(text: str, name: str, *, count: int | None = None, limit: int | None = None) -> np.ndarray:
    """A packed array as float64, checked: exactly ``count`` or at most ``limit`` finite numbers, |x| ≤ 1e9."""
    try:
        data = base64.b64decode(text, validate=True)
    except ValueError:  # binascii.Error
        raise ProtocolError(f"field {name!r} is not valid base64") from None
    if len(data) % 4 or (count is not None and len(data) != 4 * count) or (limit is not None and len(data) > 4 * limit):
        expected = f"{count} float32 values" if count is not None else f"at most {limit} float32 values"
        raise ProtocolError(f"field {name!r} holds {len(data)} bytes: {expected} expected")
    numbers = np.frombuffer(data, dtype="<f4").astype(float)
    if not np.isfinite(numbers).all() or (np.abs(numbers) > MAX_COORDINATE).any():
        raise ProtocolError(f"field {name!r} must hold finite numbers below {MAX_COORDINATE:g} in size")
    return numbers


# -- debug data riding on cmd and state (no extra message per robot and tick; docs/protocol.md, `debug`) ------------
# A frame is <u16 LE: length of the robot id><u32 LE: length of the payload><robot id, UTF-8><payload>; frames follow
# each other with nothing in between.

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
