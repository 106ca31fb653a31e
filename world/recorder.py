"""The recorder process (``swarm record``): subscribes to a run and writes one ``.rrd`` of all of it.

Design, chosen by measurement: importing and starting rerun costs ~0.7 s and ~80 MB RSS per process here, so
robots do not load it, and this process writes through ``rerun_bindings`` directly (swarm.rerun_arrow, ~0.1 s).
Each agent publishes its own planning data (population, waypoint, its imaginary map every k ticks) on
``swarm/<run>/debug/<robot>``; this one process logs that with the world's ground truth. An outside agent that
publishes the same messages is recorded the same way. A robot pays nothing when recording is off.
"""

from __future__ import annotations

import os
import queue
import sys
import time
from dataclasses import dataclass
from typing import Any

from swarm import protocol
from swarm.net import agent_config, close_session, open_session, stop_signals
from swarm.protocol import Keys, ProtocolError

__all__ = ["RecorderOptions", "run_recorder"]

VIEWER_PORT = 9876  # rerun's default: a viewer the user already has open there is reused


@dataclass(frozen=True)
class RecorderOptions:
    connect: str
    run_id: str
    out: str
    join_timeout: float = 30.0
    viewer: bool = False
    flush_every: float = 1.0  # seconds between flushes (a killed recorder loses at most this much)
    zenoh_config: str | None = None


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
    try:
        try:
            session = open_session(lambda: agent_config(options.connect, options.zenoh_config),
                                   retry_for=options.join_timeout, should_stop=lambda: stop["signal"])
        except ConnectionError as exc:
            _log(f"cannot reach {options.connect}: {exc}")
            return 3
        for key, kind in ((keys.state, "state"), (keys.all_debug, "debug"), (keys.status, "status"), (keys.all_errors, "error")):
            entities.append(session.declare_subscriber(key, lambda s, kind=kind: inbox.put((kind, (str(s.key_expr), s.payload.to_bytes())))))
        entities.append(session.liveliness().declare_subscriber(
            keys.world_alive, lambda s: inbox.put(("world", s.kind == zenoh.SampleKind.PUT)), history=True))
        info = _fetch_info(session, keys, options.join_timeout)
        if info is None:
            _log(f"no world answered for run {options.run_id!r} within {options.join_timeout:g} s")
            return 3
        # Present ourselves first, then open the file: what arrives meanwhile waits in the inbox. At a lower
        # CPU priority, so the robots and the world it records are not slowed down by it.
        entities.append(session.liveliness().declare_token(keys.recorder_alive))
        try:
            os.nice(10)
        except OSError:
            pass
        from swarm.recording import RunRecorder

        viewer = options.viewer and _display_available()
        if options.viewer and not viewer:
            _log(f"--viewer: no display here (DISPLAY and WAYLAND_DISPLAY unset); writing {options.out} only")
        try:
            recorder = RunRecorder(options.out, info, viewer_port=VIEWER_PORT if viewer else None)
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
            try:
                kind, payload = inbox.get(timeout=0.25)
            except queue.Empty:
                kind, payload = "idle", None
            if kind == "world":
                world_gone_at = None if payload else time.monotonic()
            elif kind != "idle":
                message = _dispatch(recorder, kind, payload[1], payload[0], rejected)
                if message is not None and kind == "status" and message.get("phase") == "ended":
                    _drain(inbox, recorder, rejected)
                    recorder.log_end(message)
                    return 0
            if world_gone_at is not None and time.monotonic() - world_gone_at > 1.0:
                _log("the world disappeared; closing the recording")
                return 3
            if time.monotonic() - last_flush > options.flush_every:
                recorder.flush()
                last_flush = time.monotonic()
        return 130
    finally:
        if recorder is not None:
            recorder.close()
            if rejected:
                _log(f"skipped {sum(rejected.values())} bad message(s) from {len(rejected)} key(s): {', '.join(sorted(rejected))[:300]}")
            if recorder.rec.viewer_error:
                _log(f"the live viewer was lost ({recorder.rec.viewer_error}); {options.out} is complete")
        close_session(session, entities)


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
        reason = exc.args[0] if isinstance(exc, ProtocolError) else f"malformed {kind} message ({type(exc).__name__}: {exc})"
        rejected[key] = rejected.get(key, 0) + 1
        if rejected[key] == 1:
            _log(f"skipped a bad message on {key}: {reason} (further ones from there are counted, not shown)")
            recorder.log_rejected(key, reason)
        return None


def _drain(inbox: queue.SimpleQueue, recorder, rejected: dict[str, int]) -> None:
    """Log what arrived before the end message (the last state and debug messages)."""
    while True:
        try:
            kind, payload = inbox.get_nowait()
        except queue.Empty:
            return
        if kind in ("state", "debug"):
            _dispatch(recorder, kind, payload[1], payload[0], rejected)
