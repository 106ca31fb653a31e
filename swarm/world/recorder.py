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

from swarm import defaults
from swarm.defaults import Exit
from swarm.ids import chosen
from swarm.log import say
from swarm.process.credentials import Credentials
from swarm.process.preload import preload, wait_for
from swarm.process.signals import stop_signals
from swarm.process.zenoh_transport import SessionRefused, ZenohTransport, agent_config, refusal
from swarm.protocol import Info, Keys, Phase, ProtocolError, decode
from swarm.protocol.codec import MAX_WORLD_PAYLOAD
from swarm.recording.intake import GAP_CAUSE, Intake

__all__ = ["RecorderOptions", "run_recorder"]


@dataclass(frozen=True)
class RecorderOptions:
    connect: str
    run_id: str
    out: str
    join_timeout: float = defaults.JOIN_TIMEOUT
    world_grace: float = defaults.WORLD_GRACE  # seconds a world out of sight may take to come back
    viewer: bool = False
    flush_every: float = defaults.FLUSH_EVERY  # seconds between flushes (a killed recorder loses at most this)
    batch_every: float = defaults.BATCH_EVERY  # seconds between looks at the inbox
    zenoh_config: str | None = None
    maps: str | None = None  # whose imaginary maps to record: swarm.ids.chosen (None: the first few)
    credentials: Credentials | None = None  # the recorder's user and password; None: an insecure run


def _log(text: str) -> None:
    say(f"[record] {text}")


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
    preload("swarm.recording.run_recording", "warm_up")  # if the CLI has not started it yet
    transport = None
    recorder = intake = None
    try:
        try:
            transport = ZenohTransport.open(
                lambda: agent_config(options.connect, options.zenoh_config, options.credentials),
                retry_for=options.join_timeout,
                should_stop=lambda: stop["signal"],
                probe=options.connect,
            )
        except SessionRefused:
            _log(refusal(options.connect, options.credentials))
            return Exit.REFUSED
        except ConnectionError as exc:
            refused = f" (or it refused {options.credentials.user}'s credentials)" if options.credentials else ""
            _log(f"cannot reach {options.connect}{refused}: {exc}")
            return Exit.UNREACHABLE

        # state carries the agents' debug data as its attachment; debug/<robot> is for agents that publish it apart
        for key, kind in (
            (keys.state, "state"),
            (keys.every("debug"), "debug"),
            (keys.status, "status"),
            (keys.every("errors"), "error"),
        ):
            transport.subscribe(key, lambda sample, kind=kind: inbox.put((kind, sample)), limit=MAX_WORLD_PAYLOAD)
        transport.watch_tokens(
            keys.world_alive, lambda key, present: key == keys.world_alive and inbox.put(("world", present))
        )
        # The run's facts first: a world started with --wait-for-recorder starts once our token appears, and a short
        # run can be over (its world gone, and info with it) before a query sent after the token is answered.
        info = _fetch_info(transport, keys, options.join_timeout)
        if info is None:
            _log(f"no world answered for run {options.run_id!r} within {options.join_timeout:g} s")
            return Exit.UNREACHABLE
        # Then present ourselves at once (what arrives waits in the inbox), and lower our CPU priority only once
        # ready to log: the imports run at full priority while the world and agents start, instead of crawling,
        # niced, under the run and leaving their work to its end (measured both ways: docs/recording.md).
        transport.declare_token(keys.recorder_alive)
        RunRecorder = wait_for("swarm.recording.run_recording").RunRecorder

        viewer = options.viewer and _display_available()
        if options.viewer and not viewer:
            _log(f"--viewer: no display here (DISPLAY and WAYLAND_DISPLAY unset); writing {options.out} only")
        robots = [r.id for r in info.robots]
        try:
            chosen(robots, options.maps, defaults.MAPS_RECORDED)
        except ValueError as exc:
            _log(
                f"--maps {options.maps}: {exc} in run {options.run_id} (robots: {', '.join(robots[:8])}"
                f"{', …' if len(robots) > 8 else ''}); nothing recorded"
            )
            return Exit.USAGE
        try:
            recorder = RunRecorder(
                options.out, info, viewer_port=defaults.VIEWER_PORT if viewer else None, maps=options.maps
            )
        except (OSError, RuntimeError) as exc:  # rerun reports a file it cannot create as a RuntimeError
            _log(f"cannot write recording {options.out}: {exc}")
            return Exit.UNREACHABLE
        intake = Intake(recorder, keys, info.max_ticks, _log)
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
                message = intake.take(kind, payload)
                if message is not None and kind == "status" and message.phase == Phase.ENDED:
                    _drain(batch[index + 1 :], inbox, intake, int(message.tick))
                    recorder.log_end(message)
                    return Exit.OK
            if world_gone_at is not None and time.monotonic() - world_gone_at > options.world_grace:
                _log(f"the world disappeared {options.world_grace:g} s ago; closing the recording")
                return Exit.UNREACHABLE
            flush_every = min(options.flush_every, defaults.LIVE_FLUSH_EVERY) if viewer else options.flush_every
            if time.monotonic() - last_flush > flush_every:
                recorder.flush()
                last_flush = time.monotonic()
        return Exit.INTERRUPTED
    finally:
        if recorder is not None:
            recorder.close()
        if intake is not None:
            if intake.ticks.missed:
                _log(f"missed the state of {intake.ticks.missed} tick(s) ({GAP_CAUSE}); the recording has gaps there")
            if intake.rejected:
                _log(
                    f"skipped {sum(intake.rejected.values())} bad message(s) from {len(intake.rejected)} key(s): "
                    f"{', '.join(sorted(intake.rejected))[:300]}"
                )
        if recorder is not None and recorder.viewer_error:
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


def _take_all(inbox: queue.SimpleQueue) -> list:
    items = []
    while True:
        try:
            items.append(inbox.get_nowait())
        except queue.Empty:
            return items


def _drain(pending: list, inbox: queue.SimpleQueue, intake: Intake, final_tick: int, patience: float = 0.5) -> None:
    """Log what came with or is still on its way after the end message: samples of two subscriptions can reach the
    inbox in either order, and the final tick's state was seen arriving after the end status (1 run in 5 of the
    3-robot test lost its last trail row), so wait for it a moment."""
    deadline = time.monotonic() + patience
    for kind, payload in pending:
        if kind in ("state", "debug"):
            intake.take(kind, payload)
    while True:
        last = intake.ticks.last
        waiting_for_state = last is None or last < final_tick
        try:
            kind, payload = (
                inbox.get(timeout=max(0.0, deadline - time.monotonic())) if waiting_for_state else inbox.get_nowait()
            )
        except queue.Empty:
            return
        if kind in ("state", "debug"):
            intake.take(kind, payload)
