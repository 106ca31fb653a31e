"""The recorder process (``swarm record``): subscribes to a run and writes one ``.rrd`` of all of it.

The robots never load rerun (it costs a process ~0.35 s and tens of MB). Each agent attaches its planning data
(population, waypoint, its imaginary map every k ticks) to its commands; the world passes it on, unread, attached
to the next ``state`` (no extra message per robot and tick), and this one process logs that with the world's
ground truth. Debug messages put on ``swarm/<run>/debug/<robot>`` (an outside agent's other option) are recorded
the same way. Rerun is imported on a thread while this process connects and waits for the world, so its import
costs no wall time.
"""

from __future__ import annotations

import os
import queue
import sys
import time
from dataclasses import dataclass
from typing import Any

from swarm import defaults
from swarm.defaults import Exit
from swarm.process.preload import preload, wait_for
from swarm.process.signals import stop_signals
from swarm.process.zenoh_transport import ZenohTransport, agent_config
from swarm.protocol import Debug, Error, Info, Keys, Phase, ProtocolError, State, Status, decode, unpack_debug_frames
from swarm.protocol.codec import MAX_WORLD_PAYLOAD
from swarm.protocol.convert import debug_data

__all__ = ["RecorderOptions", "run_recorder"]


@dataclass(frozen=True)
class RecorderOptions:
    connect: str
    run_id: str
    out: str
    join_timeout: float = defaults.JOIN_TIMEOUT
    viewer: bool = False
    flush_every: float = defaults.FLUSH_EVERY  # seconds between flushes (a killed recorder loses at most this)
    batch_every: float = defaults.BATCH_EVERY  # seconds between looks at the inbox
    zenoh_config: str | None = None
    map_robot: str | None = None  # whose imaginary map the 3-D view shows (None: the first robot)


def _log(text: str) -> None:
    print(f"[record] {text}", file=sys.stderr, flush=True)


def _display_available() -> bool:
    if sys.platform != "linux":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _fetch_info(transport: ZenohTransport, keys: Keys, timeout: float) -> Info | None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for reply in transport.get(keys.info, None, timeout=1.0):
            try:
                return decode(reply, Info)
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
    preload("swarm.recording.run", "warm_up")  # if the CLI has not started it yet
    transport = None
    recorder = None
    rejected: dict[str, int] = {}
    ticks = _TickGaps()
    try:
        try:
            transport = ZenohTransport.open(
                lambda: agent_config(options.connect, options.zenoh_config),
                retry_for=options.join_timeout,
                should_stop=lambda: stop["signal"],
            )
        except ConnectionError as exc:
            _log(f"cannot reach {options.connect}: {exc}")
            return Exit.UNREACHABLE

        # state carries the agents' debug data as its attachment; debug/<robot> is for agents that publish it apart
        for key, kind in (
            (keys.state, "state"),
            (keys.every("debug"), "debug"),
            (keys.status, "status"),
            (keys.every("errors"), "error"),
        ):
            transport.subscribe(key, lambda sample, kind=kind: inbox.put((kind, sample)), limit=MAX_WORLD_PAYLOAD)
        transport.watch_tokens(keys.world_alive, lambda key, present: inbox.put(("world", present)))
        # Present ourselves as soon as we are subscribed (a world started with --wait-for-recorder may start: what
        # arrives waits in the inbox), and lower our CPU priority only once ready to log: the imports run at full
        # priority while the world and agents start, instead of crawling, niced, under the run and leaving their
        # work to its end (measured both ways: docs/recording.md).
        transport.declare_token(keys.recorder_alive)
        info = _fetch_info(transport, keys, options.join_timeout)
        if info is None:
            _log(f"no world answered for run {options.run_id!r} within {options.join_timeout:g} s")
            return Exit.UNREACHABLE
        RunRecorder = wait_for("swarm.recording.run").RunRecorder

        viewer = options.viewer and _display_available()
        if options.viewer and not viewer:
            _log(f"--viewer: no display here (DISPLAY and WAYLAND_DISPLAY unset); writing {options.out} only")
        robots = [r.id for r in info.robots]
        if options.map_robot is not None and options.map_robot not in robots:
            _log(
                f"--map-robot {options.map_robot}: no such robot in run {options.run_id} "
                f"(robots: {', '.join(robots[:8])}); nothing recorded"
            )
            return Exit.USAGE
        try:
            recorder = RunRecorder(
                options.out, info, viewer_port=defaults.VIEWER_PORT if viewer else None, map_robot=options.map_robot
            )
        except (OSError, RuntimeError) as exc:  # rerun reports a file it cannot create as a RuntimeError
            _log(f"cannot write recording {options.out}: {exc}")
            return Exit.UNREACHABLE
        _lower_priority()  # from now on the robots and the world come first
        _log(f"recording run {options.run_id} to {options.out}")
        world_gone_at = None
        last_flush = time.monotonic()
        while not stop["signal"]:
            # Work in batches: what arrived in the last batch_every seconds, in one go (docs/recording.md).
            time.sleep(options.batch_every)
            batch = _take_all(inbox)
            for index, (kind, payload) in enumerate(batch):
                if kind == "world":
                    world_gone_at = None if payload else time.monotonic()
                    continue
                message = _handle(recorder, kind, payload, keys, rejected, ticks)
                if message is not None and kind == "status" and message.phase == Phase.ENDED:
                    _drain(batch[index + 1 :], inbox, recorder, keys, rejected, ticks, int(message.tick))
                    recorder.log_end(message)
                    return Exit.OK
            if world_gone_at is not None and time.monotonic() - world_gone_at > defaults.WORLD_GRACE:
                _log("the world disappeared; closing the recording")
                return Exit.UNREACHABLE
            flush_every = min(options.flush_every, defaults.LIVE_FLUSH_EVERY) if viewer else options.flush_every
            if time.monotonic() - last_flush > flush_every:
                recorder.flush()
                last_flush = time.monotonic()
        return Exit.INTERRUPTED
    finally:
        if recorder is not None:
            recorder.close()
            if ticks.missed:
                _log(
                    f"missed the state of {ticks.missed} tick(s) (dropped on the way under load); "
                    "the recording has gaps there"
                )
            if rejected:
                _log(
                    f"skipped {sum(rejected.values())} bad message(s) from {len(rejected)} key(s): "
                    f"{', '.join(sorted(rejected))[:300]}"
                )
            if recorder.viewer_error:
                _log(f"the live view failed ({recorder.viewer_error}); {options.out} is complete")
        if transport is not None:
            transport.close()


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


def _handle(recorder, kind: str, sample, keys: Keys, rejected: dict[str, int], ticks: _TickGaps):
    """One received sample: a state is logged with the debug frames it carries."""
    message = _dispatch(recorder, kind, sample.payload, sample.key, keys, rejected)
    if kind != "state":
        return message
    if message is not None:
        gap = ticks.gap(int(message.tick))
        if gap is not None:
            recorder.log_gap(*gap)
    if isinstance(sample.attachment, bytes) and sample.attachment:
        try:
            frames = unpack_debug_frames(sample.attachment)
        except ProtocolError as exc:
            _reject(recorder, f"{sample.key} (attachment)", exc.args[0], rejected)
            return message
        for robot, frame in frames:
            _dispatch(recorder, "debug", frame, keys.debug(robot), keys, rejected)
    return message


_TYPES = {"state": State, "status": Status, "error": Error, "debug": Debug}


def _dispatch(recorder, kind: str, payload, key: str, keys: Keys, rejected: dict[str, int]):
    """Decode one message and log it; None if it was unreadable. A bad message is skipped and said once per
    source in a line (and in the recording's event log): it never stops the recording."""
    try:
        if isinstance(payload, int):
            raise ProtocolError(f"payload of {payload} bytes is over the limit")
        message = decode(payload, _TYPES[kind])
        if kind == "debug":
            recorder.log_debug(debug_data(message, keys.robot_of(key, "debug")))
        elif kind == "state":
            recorder.log_state(message)
        elif kind == "error":
            recorder.log_error(message)
        return message
    except ProtocolError as exc:
        _reject(recorder, key, exc.args[0], rejected)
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
