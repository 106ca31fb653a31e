"""What can arrive at a world loop: each kind of input is its own type (the loop dispatches on the type)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["CommandArrived", "InfoAsked", "JoinAsked", "LivelinessChanged", "RecorderSeen", "StopAsked"]


@dataclass(frozen=True)
class JoinAsked:
    key: str
    payload: bytes | int | None  # an int: the size of a payload too large to have been copied
    reply: Callable[[bytes], None]


@dataclass(frozen=True)
class InfoAsked:
    key: str
    reply: Callable[[bytes], None]


@dataclass(frozen=True)
class CommandArrived:
    key: str
    payload: bytes | int
    attachment: bytes | int | None


@dataclass(frozen=True)
class LivelinessChanged:
    key: str
    present: bool


@dataclass(frozen=True)
class RecorderSeen:
    present: bool


@dataclass(frozen=True)
class StopAsked:
    reason: str
