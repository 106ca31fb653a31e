"""The rules of driving one robot, agent side: ask to join, build the planner the world's configuration names,
and answer every ``sense`` with a ``cmd`` (and, with ``debug``, the planning data attached). No I/O of its own:
:func:`run_agent` moves its messages over a transport."""

from __future__ import annotations

import os
import secrets
import threading
import time
import zlib
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from swarm import defaults
from swarm.config import ConfigError, build
from swarm.contracts import RobotBody
from swarm.core.kinds import Outcome
from swarm.core.seeding import robot_rng
from swarm.defaults import Exit
from swarm.log import line_logger
from swarm.planning.planners import Planner, make_planner, planner_class
from swarm.protocol import Error, Join, JoinOk, Keys, Phase, ProtocolError, Sense, Status, decode, encode
from swarm.protocol.codec import MAX_PAYLOAD, MAX_WORLD_PAYLOAD
from swarm.protocol.convert import command, debug_from_plan, map_grid, map_surface, observation_from_sense
from swarm.protocol.messages import DebugMap
from swarm.session.transport import Inbox, Transport

__all__ = ["AgentCore", "AgentSettings", "JoinRefused", "run_agent"]


class JoinRefused(Exception):
    """The world will not let us drive the robot (or its configuration is unusable here)."""


@dataclass(frozen=True)
class AgentSettings:
    run_id: str
    robot: str
    debug: bool = False  # attach planning data to each command (the world passes it on to recorders)
    map_every: int = defaults.MAP_EVERY  # with debug: the imaginary map every this many ticks (0: never)
    map_half_width: float = defaults.MAP_HALF_WIDTH
    map_cells: int = defaults.MAP_CELLS
    name: str = "swarm-agent"  # how the report names this agent


def _number_or_text(value: Any) -> Any:
    return float(value) if value in ("inf", "-inf") else value


def planner_from(join: JoinOk) -> Planner:
    """The planner the scenario configured for this robot, seeded as the in-process run seeds it."""
    table = {k: _number_or_text(v) for k, v in join.robot.planner.items()}
    name = table.pop("name", None)
    try:
        params = build(planner_class(str(name)).params_type, table, "planner")
    except (KeyError, ConfigError) as exc:
        raise JoinRefused(f"the world's planner configuration is unusable here: {exc}") from None
    robot = join.robot
    body = RobotBody(robot.id, robot.radius, robot.moving_step, join.dt, tuple(join.bounds), robot.sensor_range)
    return make_planner(body, str(name), params, robot_rng(int(join.seed), robot.id))


class AgentCore:
    """``driver``: what answers each observation, built from the join reply (default: the scenario's planner);
    anything with the planners' ``plan(observation) -> Plan`` (a bridge to another middleware, say)."""

    def __init__(
        self,
        settings: AgentSettings,
        *,
        pid: int | None = None,
        driver: Callable[[JoinOk], Planner] | None = None,
    ):
        self.settings = settings
        self._driver = driver or planner_from
        self.pid = os.getpid() if pid is None else pid
        self.join: JoinOk | None = None
        self.planner: Planner | None = None
        self.last_tick = -1
        self._nonce = secrets.token_hex(8)
        every = settings.map_every
        # each robot draws its map at a phase of its own, so a swarm's maps do not all fall on one tick
        self._map_phase = zlib.crc32(settings.robot.encode()) % every if every else 0

    def join_request(self) -> bytes:
        """The same bytes for every attempt: their nonce lets the world hand a repeated join the grant it made."""
        return encode(Join(robot=self.settings.robot, pid=self.pid, agent=self.settings.name, nonce=self._nonce))

    def accept_join_reply(self, payload: bytes, *, rejoin: bool = False) -> JoinOk:
        """The world's answer to our join: a join_ok (we drive the robot now) or JoinRefused with the reason.
        ``rejoin``: we drove the robot before the world went out of sight; the planner goes on with what it knows
        (its map, its trap state, its random stream), only the token is new."""
        try:
            answer = decode(payload, JoinOk)
        except ProtocolError as exc:
            try:
                refusal = decode(payload, Error)
            except ProtocolError:
                raise JoinRefused(f"unreadable join reply: {exc}") from None
            raise JoinRefused(f"join refused: {refusal.reason}") from None
        if answer.robot.id != self.settings.robot or answer.run_id != self.settings.run_id:
            raise JoinRefused(f"the join reply is for robot {answer.robot.id!r} of run {answer.run_id!r}")
        self.join = answer
        if not rejoin or self.planner is None:
            self.planner = self._driver(answer)
        return answer

    def on_sense(self, payload: bytes) -> tuple[bytes, bytes | None] | None:
        """The command for a sense message (and its planning data), or None for one that is unreadable or not
        newer than the last one answered."""
        sense = decode(payload, Sense)
        tick = int(sense.tick)
        if sense.robot != self.settings.robot or tick <= self.last_tick or tick > self.join.max_ticks:
            return None  # not ours, not newer than the last one answered, or beyond the run's end
        observation = observation_from_sense(sense)
        self.last_tick = observation.tick
        started = time.perf_counter()
        plan = self.planner.plan(observation)
        plan_ms = (time.perf_counter() - started) * 1e3
        if plan.velocity is not None:
            cmd = encode(command(observation.tick, None, self.join.token, plan_ms=plan_ms, velocity=plan.velocity))
        else:
            cmd = encode(command(observation.tick, plan.waypoint, self.join.token, plan_ms=plan_ms))
        if not self.settings.debug:
            return cmd, None
        debug = encode(debug_from_plan(observation, plan, plan_ms, self._surface(observation)))
        return cmd, debug if len(debug) <= MAX_PAYLOAD else None

    def _surface(self, observation) -> DebugMap | None:
        s = self.settings
        if not s.map_every or (observation.tick + self._map_phase) % s.map_every:
            return None
        points, origin, cell = map_grid(observation.position, s.map_half_width, s.map_cells)
        values = self.planner.map_values(points)
        if values is None:
            return None
        return map_surface(origin, cell, values.reshape(s.map_cells, s.map_cells))

    @staticmethod
    def ended(payload: bytes) -> Outcome | None:
        """The outcome if this status message says the run has ended."""
        try:
            status = decode(payload, Status)
        except ProtocolError:
            return None
        return status.outcome if status.phase == Phase.ENDED else None


# -- the loop --------------------------------------------------------------------------------------------------------


class _Stop(Exception):
    def __init__(self, code: Exit, message: str):
        super().__init__(message)
        self.code, self.message = code, message


def _log_as(robot: str) -> Callable[[str], None]:
    return line_logger(f"agent {robot}")


def run_agent(
    core: AgentCore,
    transport: Transport,
    inbox: Inbox,
    *,
    join_timeout: float = defaults.JOIN_TIMEOUT,
    world_grace: float = defaults.WORLD_GRACE,
    log: Callable[[str], None] | None = None,
    answer_on_arrival: bool = False,
) -> Exit:
    """Join, then plan for every sense until the run ends (or the world goes away); the process's exit code.
    A ``("stop", None)`` put into the inbox (a signal) ends it with Exit.INTERRUPTED.

    ``answer_on_arrival``: in a lockstep run, plan and put the command on the transport's thread that delivers the
    sense, instead of handing it to this loop (measured: 0.05 ms less CPU per tick, one wake-up less); only for
    a driver that never waits on the transport itself (our planners, not a bridge that waits for another
    middleware's answer)."""
    settings = core.settings
    log = log or _log_as(settings.robot)
    keys = Keys(settings.run_id)
    answer: _Answer | None = None
    try:
        # only samples whose key is exactly ours count: a put on swarm/*/status reaches this subscriber too
        exactly = lambda key, kind: lambda s: s.key == key and inbox.put((kind, s.payload))  # noqa: E731
        transport.watch_tokens(
            keys.world_alive, lambda key, present: key == keys.world_alive and inbox.put(("world", present))
        )
        transport.subscribe(keys.status, exactly(keys.status, "status"), limit=MAX_WORLD_PAYLOAD)
        join = _join(core, transport, inbox, keys, join_timeout)
        put_command = transport.publisher(keys.cmd(settings.robot))
        sense_key = keys.sense(settings.robot)
        if answer_on_arrival and join.mode == "lockstep":
            # answered where it arrives: no hand-over to this thread, no wake-up of it (the plan is all an agent
            # should cost). An agent that misses a deadline answers the senses that came meanwhile in order, one
            # late plan each (the world's next sense waits for every command or the step timeout, so at most one
            # or two queue up); while a plan runs, Zenoh's one thread sends nothing, so a plan longer than the
            # session lease (docs/protocol.md) would cost the robot its link
            answer = _Answer(core, put_command, inbox, log)
            transport.subscribe(sense_key, lambda s: s.key == sense_key and answer(s.payload), limit=MAX_WORLD_PAYLOAD)
        else:  # realtime: senses come every period and may queue up behind a slow plan: the loop answers the newest
            transport.subscribe(sense_key, exactly(sense_key, "sense"), limit=MAX_WORLD_PAYLOAD)
        transport.declare_token(keys.alive(settings.robot))
        log(f"joined run {settings.run_id} at tick {join.tick} (pid {core.pid})")

        def rejoin(gone_for: float) -> None:
            log(f"the world is back after {gone_for:.1f} s out of sight; joining again")
            again = _join(core, transport, inbox, keys, join_timeout, rejoin=True)
            log(f"rejoined run {settings.run_id} at tick {again.tick}")

        try:
            return _loop(core, inbox, put_command, world_grace, log, rejoin)
        finally:
            if answer is not None:
                answer.stop()  # before the transport closes: a publisher in use cannot be undeclared
    except _Stop as stop:
        log(stop.message)
        return stop.code


class _Answer:
    """Plans for each sense on the transport's thread that delivers it and puts the command. A fault other than an
    unreadable message goes to the loop, which raises it (the agent fails as if it had planned there itself)."""

    STOP_WAIT = 5.0  # seconds :meth:`stop` waits for an answer being planned (a plan takes milliseconds)

    def __init__(self, core: AgentCore, put_command, inbox: Inbox, log: Callable[[str], None]):
        self.core, self.put_command, self.inbox, self.log = core, put_command, inbox, log
        self.stopped = False  # the loop has ended: the session is closing, nothing more is answered
        self._busy = threading.Lock()  # held while an answer is planned and put

    def __call__(self, payload: bytes | int) -> None:
        with self._busy:
            if self.stopped:
                return
            try:
                answer = self.core.on_sense(payload)
                if answer is not None:
                    self.put_command(*answer)
            except ProtocolError as exc:
                self.log(f"ignored an unreadable sense message: {exc}")
            except BaseException as exc:  # handed to the loop, which raises it
                self.stopped = True
                self.inbox.put(("fault", exc))

    def stop(self) -> None:
        """Answer nothing more, once the answer being planned (if one is) has been put: the session closes next,
        and Zenoh refuses to undeclare a publisher another thread is putting on ("Already borrowed", seen when a
        run ended while the last sense was being answered)."""
        waited = self._busy.acquire(timeout=self.STOP_WAIT)
        self.stopped = True
        if waited:
            self._busy.release()


def _join(
    core: AgentCore, transport: Transport, inbox: Inbox, keys: Keys, timeout: float, *, rejoin: bool = False
) -> JoinOk:
    """Ask the world for our robot until it answers or the join timeout passes (the world may start later)."""
    deadline = inbox.clock() + timeout
    request = core.join_request()
    while True:
        _stop_if_asked(inbox)
        for reply in transport.get(keys.join(core.settings.robot), request, timeout=1.0):
            try:
                return core.accept_join_reply(reply, rejoin=rejoin)
            except JoinRefused as exc:
                raise _Stop(Exit.REFUSED, str(exc)) from None
        if inbox.clock() >= deadline:
            raise _Stop(Exit.UNREACHABLE, f"no world answered for run {keys.run_id!r} within {timeout:g} s")
        # a world that came back is asked again soon (every tick the robot is not driven counts); one that is
        # starting, by every agent of the swarm, at a gentler pace
        time.sleep(0.05 if rejoin else 0.2)


def _stop_if_asked(inbox: Inbox) -> None:
    kept = []
    while (item := inbox.get(0)) is not None:
        if item[0] == "stop":
            raise _Stop(Exit.INTERRUPTED, "interrupted")
        if item[0] == "status" and (outcome := AgentCore.ended(item[1])) is not None:
            raise _Stop(Exit.OK, f"run ended: {outcome}")  # while we were joining again
        kept.append(item)
    for item in kept:
        inbox.put(item)


def _loop(
    core: AgentCore,
    inbox: Inbox,
    put_command,
    world_grace: float,
    log: Callable[[str], None],
    rejoin: Callable[[float], None],
) -> Exit:
    """Answer senses until the run ends. When the world's liveliness token vanishes (its process died, or the link
    to it is cut: both look alike from here) we wait ``world_grace`` seconds for it to come back, then join again
    with the same nonce: a world that lost us grants the robot anew (it held meanwhile), one that did not hands our
    token back."""
    world_gone_at: float | None = None
    said_gone = False  # a world that ends leaves a moment after its last status: say nothing of that moment
    backlog: deque = deque()
    while True:
        item = backlog.popleft() if backlog else inbox.get(0.25)
        kind, value = item if item is not None else ("idle", None)
        if kind == "stop":
            raise _Stop(Exit.INTERRUPTED, "interrupted")
        if kind == "fault":
            raise value
        if kind == "world":
            if value and world_gone_at is not None:
                gone_for, world_gone_at = inbox.clock() - world_gone_at, None
                rejoin(gone_for)
            elif not value and world_gone_at is None:
                world_gone_at, said_gone = inbox.clock(), False
        elif kind == "status":
            outcome = core.ended(value)
            if outcome is not None:
                log(f"run ended: {outcome}")
                return Exit.OK
        elif kind == "sense":
            value = _newest_sense(inbox, value, backlog)
            try:
                answer = core.on_sense(value)
            except ProtocolError as exc:
                log(f"ignored an unreadable sense message: {exc}")
                continue
            if answer is not None:
                put_command(*answer)
        if world_gone_at is not None and not said_gone and inbox.clock() - world_gone_at > min(1.0, world_grace):
            said_gone = True
            log(f"the world is out of sight; waiting up to {world_grace:g} s for it to come back")
        if world_gone_at is not None and inbox.clock() - world_gone_at > world_grace:
            raise _Stop(Exit.UNREACHABLE, f"the world disappeared (its session ended {world_grace:g} s ago); exiting")


def _newest_sense(inbox: Inbox, payload: bytes, backlog: deque) -> bytes:
    """If several sense messages queued up (we were slow), only the newest matters; other items wait their turn."""
    while (item := inbox.get(0)) is not None:
        if item[0] == "sense":
            payload = item[1]
        else:
            backlog.append(item)
    return payload
