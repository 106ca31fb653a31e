"""What a recorder takes from the network, and what it refuses: only messages on their exact keys, every field
checked, ticks within the run and never going back; a bad message is skipped — the recording goes on — and named
once per key. No rerun here: the intake hands checked messages to a sink (a :class:`RunRecorder`)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from swarm.protocol import Debug, Error, Keys, ProtocolError, State, Status, decode, unpack_debug_frames
from swarm.protocol.convert import debug_data
from swarm.session.transport import Sample

__all__ = ["GAP_CAUSE", "Intake", "TickGaps"]

# why a tick's state is missing from a recording: lost on the way, or a state that came out of order (a forged one
# ahead of the run, in an insecure run) made the real ones be skipped
GAP_CAUSE = "not received: its link was cut, or it was dropped under load, or skipped as out of order"

_TYPES = {"state": State, "status": Status, "error": Error, "debug": Debug}


class TickGaps:
    """Notices state messages that never arrived (a subscriber that falls behind has them dropped)."""

    def __init__(self) -> None:
        self.last: int | None = None
        self.missed = 0

    def gap(self, tick: int) -> tuple[int, int] | None:
        last, self.last = self.last, tick if self.last is None else max(self.last, tick)
        if last is not None and tick > last + 1:
            self.missed += tick - last - 1
            return last + 1, tick - 1
        return None


class Intake:
    def __init__(self, sink: Any, keys: Keys, max_ticks: int, log: Callable[[str], None]):
        self.sink, self.keys, self.max_ticks, self.log = sink, keys, max_ticks, log
        self.rejected: dict[str, int] = {}  # key -> bad messages skipped
        self.ticks = TickGaps()

    def take(self, kind: str, sample: Sample):
        """One received sample; the decoded message, or None if it was refused. A state is logged with the debug
        frames it carries."""
        message = self._dispatch(kind, sample.payload, sample.key)
        if kind != "state" or message is None:
            return message
        if isinstance(sample.attachment, bytes) and sample.attachment:
            try:
                frames = unpack_debug_frames(sample.attachment)
            except ProtocolError as exc:
                self._reject(f"{sample.key} (attachment)", exc.args[0])
                return message
            for robot, frame in frames:
                self._dispatch("debug", frame, self.keys.debug(robot))
        return message

    def _exact(self, kind: str, key: str) -> None:
        """A sample on a key expression with wildcards (``swarm/*/state``) reaches our subscriber too: refuse it."""
        if kind in ("state", "status"):
            expected = self.keys.state if kind == "state" else self.keys.status
        else:
            expected = (self.keys.debug if kind == "debug" else self.keys.errors)(
                self.keys.robot_of(key, "debug" if kind == "debug" else "errors")
            )
        if key != expected:
            raise ProtocolError(f"not the run's own key ({key[:120]!r} is not {expected!r})")

    def _in_range(self, tick: int) -> None:
        if tick > self.max_ticks:
            raise ProtocolError(f"tick {tick} is beyond the run's last tick {self.max_ticks}")

    def _dispatch(self, kind: str, payload: Any, key: str):
        try:
            self._exact(kind, key)
            if isinstance(payload, int):
                raise ProtocolError(f"payload of {payload} bytes is over the limit")
            message = decode(payload, _TYPES[kind])
            if kind == "debug":
                data = debug_data(message, self.keys.robot_of(key, "debug"))
                self._in_range(data.tick)
                self.sink.log_debug(data)
            elif kind == "state":
                self._in_range(int(message.tick))
                if self.ticks.last is not None and message.tick <= self.ticks.last:
                    raise ProtocolError(f"tick {message.tick} is not after the last state's tick {self.ticks.last}")
                gap = self.ticks.gap(int(message.tick))
                if gap is not None:
                    self.sink.log_gap(*gap)
                self.sink.log_state(message)
            elif kind == "error":
                self.sink.log_error(message)
            else:
                self._in_range(int(message.tick))
            return message
        except ProtocolError as exc:
            self._reject(key, exc.args[0])
            return None

    def _reject(self, key: str, reason: str) -> None:
        self.rejected[key] = self.rejected.get(key, 0) + 1
        if self.rejected[key] == 1:
            self.log(f"skipped a bad message on {key[:200]}: {reason} (further ones from there are counted, not shown)")
            self.sink.log_rejected(key[:200], reason)
