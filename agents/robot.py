"""A robot agent process: joins a run, then per tick decodes what it senses, plans, and publishes its waypoint.

One loop, no numerics of its own: the planner is the same core object the in-process bench uses, built from
the configuration the world sends at join, with the same seeded random stream.
"""

from __future__ import annotations

import os
import queue
import sys
import time
import zlib
from dataclasses import dataclass
from typing import Any

from swarm import protocol
from swarm.config import ConfigError, build
from swarm.core.seeding import robot_rng
from swarm.planning.planners import make_planner, planner_class
from swarm.planning.planners.base import RobotBody
from swarm.process.net import agent_config, close_session, open_session, stop_signals
from swarm.protocol import Keys, ProtocolError, encode

__all__ = ["EXIT_OK", "EXIT_REFUSED", "EXIT_WORLD_GONE", "AgentOptions", "run_agent"]

EXIT_OK = 0
EXIT_WORLD_GONE = 3
EXIT_REFUSED = 4
EXIT_INTERRUPTED = 130


@dataclass(frozen=True)
class AgentOptions:
    connect: str
    run_id: str
    robot: str
    join_timeout: float = 30.0  # seconds to find the world and join
    world_grace: float = 1.0  # seconds after the world's liveliness token vanished before giving up
    zenoh_config: str | None = None
    debug: bool = False  # attach planning data to each command (the world passes it on to recorders)
    map_every: int = 20  # with debug: include the imaginary map every this many ticks (0: never)
    map_half_width: float = 6.0  # metres around the robot
    map_cells: int = 25  # per side


class _Stop(Exception):
    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code = code
        self.message = message


def _log(robot: str, text: str) -> None:
    print(f"[agent {robot}] {text}", file=sys.stderr, flush=True)


def _join(session, keys: Keys, options: AgentOptions, stopping) -> dict[str, Any]:
    """Ask the world for our robot until it answers or the join timeout passes (the world may start later)."""
    deadline = time.monotonic() + options.join_timeout
    request = encode(protocol.join_request(options.robot, os.getpid(), "swarm-agent"))
    while not stopping():
        for reply in session.get(keys.join(options.robot), payload=request, timeout=1.0):
            if reply.ok is None:
                continue
            try:
                message = protocol.decode(reply.ok.payload.to_bytes())
            except ProtocolError as exc:
                raise _Stop(EXIT_REFUSED, f"unreadable join reply: {exc}") from None
            if message.get("type") == "join_ok":
                return message
            raise _Stop(EXIT_REFUSED, f"join refused: {message.get('reason', message)}")
        if time.monotonic() >= deadline:
            raise _Stop(
                EXIT_WORLD_GONE,
                f"no world answered on {options.connect} for run {options.run_id!r} within {options.join_timeout:g} s",
            )
        time.sleep(0.2)
    raise _Stop(EXIT_INTERRUPTED, "interrupted")


def _planner_from(join: dict[str, Any]):
    robot = join["robot"]
    planner_table = dict(robot["planner"])
    name = planner_table.pop("name")
    try:
        params = build(planner_class(name).params_type, planner_table, "planner")
    except (KeyError, ConfigError) as exc:
        raise _Stop(EXIT_REFUSED, f"the world's planner configuration is unusable here: {exc}") from None
    body = RobotBody(
        robot["id"], float(robot["radius"]), float(robot["moving_step"]), float(join["dt"]), tuple(join["bounds"])
    )
    return make_planner(body, name, params, robot_rng(int(join["seed"]), robot["id"]))


def run_agent(options: AgentOptions) -> int:
    keys = Keys(options.run_id)
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    stop = {"signal": False}

    def on_signal(signum):
        stop["signal"] = True
        inbox.put(("signal", None))

    with stop_signals(on_signal):
        return _run(options, keys, inbox, stop, [])


def _run(options: AgentOptions, keys: Keys, inbox: queue.SimpleQueue, stop: dict, entities: list) -> int:
    import zenoh

    session = None
    try:
        try:
            session = open_session(
                lambda: agent_config(options.connect, options.zenoh_config),
                retry_for=options.join_timeout,
                should_stop=lambda: stop["signal"],
            )
        except ConnectionError as exc:
            raise _Stop(EXIT_WORLD_GONE, f"cannot reach {options.connect}: {exc}") from None
        entities.append(
            session.liveliness().declare_subscriber(
                keys.world_alive, lambda s: inbox.put(("world", s.kind == zenoh.SampleKind.PUT)), history=True
            )
        )
        entities.append(session.declare_subscriber(keys.status, lambda s: inbox.put(("status", s.payload.to_bytes()))))
        join = _join(session, keys, options, lambda: stop["signal"])
        token = join["token"]
        planner = _planner_from(join)
        entities.append(
            session.declare_subscriber(keys.sense(options.robot), lambda s: inbox.put(("sense", s.payload.to_bytes())))
        )
        entities.append(session.liveliness().declare_token(keys.alive(options.robot)))
        command_pub = session.declare_publisher(keys.cmd(options.robot), encoding=zenoh.Encoding.APPLICATION_JSON)
        entities.append(command_pub)
        _log(options.robot, f"joined run {options.run_id} at tick {join['tick']} (pid {os.getpid()})")
        return _loop(options, inbox, planner, token, command_pub)
    except _Stop as stopped:
        if stopped.code != EXIT_OK:
            _log(options.robot, stopped.message)
        return stopped.code
    finally:
        close_session(session, entities)


def _loop(options: AgentOptions, inbox, planner, token: str, command_pub) -> int:
    map_phase = zlib.crc32(options.robot.encode()) % options.map_every if options.map_every else 0
    world_gone_at: float | None = None
    last_tick = -1
    while True:
        try:
            kind, value = inbox.get(timeout=0.25)
        except queue.Empty:
            kind, value = "idle", None
        if kind == "signal":
            raise _Stop(EXIT_INTERRUPTED, "interrupted")
        if kind == "world":
            world_gone_at = None if value else time.monotonic()
        elif kind == "status":
            try:
                status = protocol.decode(value, "status")
            except ProtocolError:
                continue
            if status.get("phase") == "ended":
                _log(options.robot, f"run ended: {status.get('outcome')}")
                return EXIT_OK
        elif kind == "sense":
            value = _newest_sense(inbox, value)
            try:
                observation = protocol.observation_from_message(protocol.decode(value, "sense"))
            except ProtocolError as exc:
                _log(options.robot, f"ignored an unreadable sense message: {exc}")
                continue
            if observation.tick <= last_tick:
                continue
            last_tick = observation.tick
            started = time.perf_counter()
            plan = planner.plan(observation)
            plan_ms = (time.perf_counter() - started) * 1e3
            command = encode(protocol.command_message(observation.tick, plan.waypoint, token, plan_ms=plan_ms))
            if options.debug:  # the planning data rides on the command: no extra message (docs/protocol.md)
                surface = _surface(options, planner, observation, map_phase)
                command_pub.put(command, attachment=encode(protocol.debug_message(observation, plan, plan_ms, surface)))
            else:
                command_pub.put(command)
        if world_gone_at is not None and time.monotonic() - world_gone_at > options.world_grace:
            raise _Stop(EXIT_WORLD_GONE, "the world disappeared (its session ended); exiting")


def _surface(options: AgentOptions, planner, observation, phase: int) -> dict[str, Any] | None:
    """The imaginary map every ``map_every`` ticks, at a phase of each robot's own so the maps of a swarm do not
    all fall on the same tick (one burst of work for the recorder)."""
    if not options.map_every or (observation.tick + phase) % options.map_every:
        return None
    points, origin, cell = protocol.map_grid(observation.position, options.map_half_width, options.map_cells)
    values = planner.map_values(points)
    if values is None:
        return None
    return protocol.map_surface(origin, cell, values.reshape(options.map_cells, options.map_cells))


def _newest_sense(inbox: queue.SimpleQueue, payload: bytes) -> bytes:
    """If several sense messages queued up (we were slow), only the newest matters; keep other items."""
    others = []
    while True:
        try:
            item = inbox.get_nowait()
        except queue.Empty:
            break
        if item[0] == "sense":
            payload = item[1]
        else:
            others.append(item)
    for item in others:
        inbox.put(item)
    return payload
