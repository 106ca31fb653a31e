"""The recorder process (``swarm record``): subscribes to a run and writes one ``.rrd`` of all of it.

Design, chosen by measurement: importing and starting rerun costs ~0.7 s and ~80 MB RSS per process here, so
robots do not load it, and this process writes through ``rerun_bindings`` directly
(swarm.recording.rerun_arrow, ~0.1 s).
Each agent attaches its own planning data (population, waypoint, its imaginary map every k ticks) to its commands;
the world passes it on, unread, attached to the next ``state`` (no extra message per robot and tick), and this one
process logs that with the world's ground truth. Debug messages put on ``swarm/<run>/debug/<robot>`` (an outside
agent's other option) are recorded the same way. A robot pays nothing when recording is off.
"""

from __future__ import annotations

import os
import queue
import sys
import time
from dataclasses import dataclass
from typing import Any

from swarm import protocol
from swarm.process.net import agent_config, close_session, open_session, stop_signals
from swarm.protocol import Keys, ProtocolError

__all__ = ["RecorderOptions", "run_recorder"]

VIEWER_PORT = 9876  # rerun's default: a viewer the user already has open there is reused
LIVE_FLUSH_EVERY = 0.2  # seconds: rows reach a live viewer in batches this long (the file alone: flush_every)


@dataclass(frozen=True)
class RecorderOptions:
    connect: str
    run_id: str
    out: str
    join_timeout: float = 30.0
    viewer: bool = False
    flush_every: float = 1.0  # seconds between flushes (a killed recorder loses at most this much)
    batch_every: float = 0.1  # seconds between looks at the inbox
    zenoh_config: str | None = None
    map_robot: str | None = None  # whose imaginary map the 3-D view shows (None: the first robot)


def _log(text: str) -> None:
    print(f"[record] {text}", file=sys.stderr, flush=True)


def _display_available() -> bool:
    if sys.platform != "linux":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _fetch_info(session, keys: Keys, timeout: float) -> dict[str, Any] | None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for reply in session.get(keys.info, timeout=1.0):
            if reply.ok is not None:
                try:
                    return protocol.decode(reply.ok.payload.to_bytes(), "info")
                except ProtocolError:
                    return None
        time.sleep(0.2)
    return None


def run_recorder(options: RecorderOptions) -> int:
    keys = Keys(options.run_id)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    stop = {"signal": False}

    def on_signal(signum):
        stop["signal"] = True

    with stop_signals(on_signal):
        return _record(options, keys, inbox, stop)


def _record(options: RecorderOptions, keys: Keys, inbox: queue.SimpleQueue, stop: dict) -> int:
    import zenoh

    session = None
    entities: list[Any] = []
    recorder = None
    rejected: dict[str, int] = {}
    ticks = _TickGaps()
    try:
        try:
            session = open_session(
                lambda: agent_config(options.connect, options.zenoh_config),
                retry_for=options.join_timeout,
                should_stop=lambda: stop["signal"],
            )
        except ConnectionError as exc:
            _log(f"cannot reach {options.connect}: {exc}")
            return 3

        def on_sample(sample, kind):
            attachment = sample.attachment
            inbox.put(
                (
                    kind,
                    (
                        str(sample.key_expr),
                        sample.payload.to_bytes(),
                        None if attachment is None else attachment.to_bytes(),
                    ),
                )
            )

        # state carries the agents' debug data as its attachment; debug/<robot> is for agents that publish it apart
        for key, kind in (
            (keys.state, "state"),
            (keys.all_debug, "debug"),
            (keys.status, "status"),
            (keys.all_errors, "error"),
        ):
            entities.append(session.declare_subscriber(key, lambda s, kind=kind: on_sample(s, kind)))
        entities.append(
            session.liveliness().declare_subscriber(
                keys.world_alive, lambda s: inbox.put(("world", s.kind == zenoh.SampleKind.PUT)), history=True
            )
        )
        # Present ourselves as soon as we are subscribed (a waiting world may start), then do the rest at a lower
        # CPU priority so the robots and the world it records are not slowed down by it: what arrives meanwhile
        # waits in the inbox.
        entities.append(session.liveliness().declare_token(keys.recorder_alive))
        _lower_priority()
        info = _fetch_info(session, keys, options.join_timeout)
        if info is None:
            _log(f"no world answered for run {options.run_id!r} within {options.join_timeout:g} s")
            return 3
        from swarm.recording.run import RunRecorder

        viewer = options.viewer and _display_available()
        if options.viewer and not viewer:
            _log(f"--viewer: no display here (DISPLAY and WAYLAND_DISPLAY unset); writing {options.out} only")
        robots = [r.get("id") for r in info.get("robots", []) if isinstance(r, dict)]
        if options.map_robot is not None and options.map_robot not in robots:
            _log(
                f"--map-robot {options.map_robot}: no such robot in run {options.run_id} (robots: "
                f"{', '.join(map(str, robots[:8]))}); nothing recorded"
            )
            return 2
        try:
            recorder = RunRecorder(
                options.out, info, viewer_port=VIEWER_PORT if viewer else None, map_robot=options.map_robot
            )
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            _log(f"the world's info message is unusable ({type(exc).__name__}: {exc}); nothing recorded")
            return 3
        except (OSError, RuntimeError) as exc:  # rerun reports a file it cannot create as a RuntimeError
            _log(f"cannot write recording {options.out}: {exc}")
            return 3
        _log(f"recording run {options.run_id} to {options.out}")
        world_gone_at = None
        last_flush = time.monotonic()
        while not stop["signal"]:
            # Work in batches: what arrived in the last batch_every seconds, in one go. Woken per message, this
            # process took 12 % more CPU (0.59 against 0.52 CPU-s for a 600-tick, 5-robot run, median of 4).
            time.sleep(options.batch_every)
            batch = _take_all(inbox)
            for index, (kind, payload) in enumerate(batch):
                if kind == "world":
                    world_gone_at = None if payload else time.monotonic()
                    continue
                message = _handle(recorder, kind, payload, keys, rejected, ticks)
                if message is not None and kind == "status" and message.get("phase") == "ended":
                    _drain(batch[index + 1 :], inbox, recorder, keys, rejected, ticks, message.get("tick"))
                    recorder.log_end(message)
                    return 0
            if world_gone_at is not None and time.monotonic() - world_gone_at > 1.0:
                _log("the world disappeared; closing the recording")
                return 3
            if time.monotonic() - last_flush > (
                min(options.flush_every, LIVE_FLUSH_EVERY) if viewer else options.flush_every
            ):
                recorder.flush()
                last_flush = time.monotonic()
        return 130
    finally:
        if recorder is not None:
            recorder.close()
            if ticks.missed:
                _log(
                    f"missed the state of {ticks.missed} tick(s) (dropped on the way under load); the "
                    "recording has gaps there"
                )
            if rejected:
                _log(
                    f"skipped {sum(rejected.values())} bad message(s) from {len(rejected)} key(s): "
                    f"{', '.join(sorted(rejected))[:300]}"
                )
            if recorder.rec.viewer_error:
                _log(f"the live viewer was lost ({recorder.rec.viewer_error}); {options.out} is complete")
        close_session(session, entities)


def _lower_priority(niceness: int = 10) -> None:
    """Nice every thread of this process, Zenoh's and rerun's included (on Linux niceness is per thread, and
    ``os.nice`` alone would leave the network threads at full priority); threads started later inherit it."""
    try:
        threads = [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        threads = [0]
    for thread in threads:
        try:
            os.setpriority(os.PRIO_PROCESS, thread, niceness)
        except OSError:
            pass


class _TickGaps:
    """Notices state messages that never arrived (a subscriber that falls behind has them dropped)."""

    def __init__(self):
        self.last: int | None = None
        self.missed = 0

    def gap(self, tick: int) -> tuple[int, int] | None:
        last, self.last = self.last, tick if self.last is None else max(self.last, tick)
        if last is not None and tick > last + 1:
            self.missed += tick - last - 1
            return last + 1, tick - 1
        return None


def _handle(
    recorder, kind: str, payload: tuple, keys: Keys, rejected: dict[str, int], ticks: _TickGaps
) -> dict[str, Any] | None:
    """One received sample: a state is logged with the debug frames it carries."""
    key, data, attachment = payload
    message = _dispatch(recorder, kind, data, key, rejected)
    if kind != "state":
        return message
    if message is not None:
        gap = ticks.gap(message["tick"])
        if gap is not None:
            recorder.log_gap(*gap)
    if attachment:
        try:
            frames = protocol.unpack_debug_frames(attachment)
        except ProtocolError as exc:
            _reject(recorder, f"{key} (attachment)", exc.args[0], rejected)
            return message
        for robot, frame in frames:
            _dispatch(recorder, "debug", frame, keys.debug(robot), rejected)
    return message


def _dispatch(recorder, kind: str, payload: bytes, key: str, rejected: dict[str, int]) -> dict[str, Any] | None:
    """Decode one message and log it; None if it was unreadable. A bad message is skipped and said once per
    source in a line (and in the recording's event log): it never stops the recording."""
    try:
        if kind == "debug":
            message = protocol.parse_debug(payload, key.rsplit("/", 1)[-1])
        elif kind == "state":
            message = protocol.parse_state(payload)
        else:
            message = protocol.decode(payload, kind)
        log = {"state": recorder.log_state, "debug": recorder.log_debug, "error": recorder.log_error}.get(kind)
        if log is not None:
            log(message)
        return message
    except (ProtocolError, KeyError, TypeError, ValueError, IndexError) as exc:
        reason = (
            exc.args[0] if isinstance(exc, ProtocolError) else f"malformed {kind} message ({type(exc).__name__}: {exc})"
        )
        _reject(recorder, key, reason, rejected)
        return None


def _reject(recorder, key: str, reason: str, rejected: dict[str, int]) -> None:
    rejected[key] = rejected.get(key, 0) + 1
    if rejected[key] == 1:
        _log(f"skipped a bad message on {key}: {reason} (further ones from there are counted, not shown)")
        recorder.log_rejected(key, reason)


def _take_all(inbox: queue.SimpleQueue) -> list:
    items = []
    while True:
        try:
            items.append(inbox.get_nowait())
        except queue.Empty:
            return items


def _drain(
    pending: list,
    inbox: queue.SimpleQueue,
    recorder,
    keys: Keys,
    rejected: dict[str, int],
    ticks: _TickGaps,
    final_tick: Any,
    patience: float = 0.5,
) -> None:
    """Log what came with or is still on its way after the end message: samples of two subscriptions can reach the
    inbox in either order, and the final tick's state was seen arriving after the end status (1 run in 5 of the
    3-robot test lost its last trail row), so wait for it a moment."""
    deadline = time.monotonic() + patience
    for kind, payload in pending:
        if kind in ("state", "debug"):
            _handle(recorder, kind, payload, keys, rejected, ticks)
    while True:
        waiting_for_state = isinstance(final_tick, int) and (ticks.last is None or ticks.last < final_tick)
        try:
            kind, payload = (
                inbox.get(timeout=max(0.0, deadline - time.monotonic())) if waiting_for_state else inbox.get_nowait()
            )
        except queue.Empty:
            return
        if kind in ("state", "debug"):
            _handle(recorder, kind, payload, keys, rejected, ticks)
