"""The rules of a run, world side: who may join and drive which robot, which commands count, when a tick ends,
what is published and what the report says. No I/O of its own: messages leave through the ``send`` it is given,
time comes from its ``clock``, and :func:`swarm.session.world_loop.run_world` feeds it what arrives. The world
process runs it over Zenoh; tests run it over :class:`swarm.session.transport.MemoryNetwork`.
"""

from __future__ import annotations

import math
import os
import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from msgspec import UNSET

from swarm import defaults
from swarm.contracts import VelocityCommand
from swarm.core.kinds import Outcome, RobotStatus
from swarm.core.report import collision_totals
from swarm.core.scenario import Scenario
from swarm.core.simulation import World
from swarm.log import say
from swarm.protocol import (
    UNKNOWN_ROBOT,
    Error,
    Info,
    Join,
    JoinOk,
    Keys,
    Mode,
    Phase,
    ProtocolError,
    Severity,
    Status,
    decode,
    encode,
    pack_debug_frames,
    too_large,
)
from swarm.protocol.convert import state_from_world
from swarm.protocol.messages import Cmd
from swarm.protocol.sense_codec import SenseEncoder
from swarm.session.admission import Admission, Change, pid_note
from swarm.session.budget import AnswerBudget, DropCounter
from swarm.session.events import CommandArrived, InfoAsked, JoinAsked, LivelinessChanged, RecorderSeen, StopAsked
from swarm.session.run_report import Counters, Timing, run_report
from swarm.session.world_messages import info_message, join_ok_message

__all__ = ["Send", "WorldHost", "WorldSettings"]

Send = Callable[[str, bytes, bytes | None, bool], None]  # key, payload, attachment, reliable
STEP_TOLERANCE = 1e-6  # relative: a waypoint this little beyond the moving step is rounding, not a request to clip


@dataclass(frozen=True)
class WorldSettings:
    run_id: str
    mode: Mode = Mode.LOCKSTEP
    tick_period: float = defaults.TICK_PERIOD
    step_timeout: float = defaults.STEP_TIMEOUT
    join_timeout: float = defaults.JOIN_TIMEOUT
    rejoin_timeout: float | None = None  # None: the join timeout
    wait_for_recorder: bool = False  # do not start before a recorder's liveliness token is present
    trajectories: bool = False  # keep every robot's path for the report

    @property
    def tick_deadline(self) -> float:
        """Seconds from a tick's sense messages to its step at the latest."""
        return self.step_timeout if self.mode == Mode.LOCKSTEP else self.tick_period


def _log_to_stderr(text: str) -> None:
    say(f"[world] {text}")


class WorldHost:
    def __init__(
        self,
        scenario: Scenario,
        seed: int,
        settings: WorldSettings,
        send: Send,
        *,
        clock: Callable[[], float] = time.monotonic,
        log: Callable[[str], None] = _log_to_stderr,
        new_token: Callable[[], str] = lambda: secrets.token_hex(16),
        cpu_clock: Callable[[], float] = time.process_time,
    ):
        self.scenario, self.seed, self.settings = scenario, seed, settings
        self.keys = Keys(settings.run_id)
        self.world = World(scenario)
        self.admission = Admission(self.world.robot_ids, clock, new_token)
        self.drivers = self.admission.drivers
        self.phase = Phase.WAITING
        self.outcome: Outcome | None = None
        self.counters = Counters()
        self.dropped = DropCounter()  # the loop counts what it drops here
        self.recorder_present = False
        self.timing = Timing()
        self._send, self._clock, self._log = send, clock, log
        self._cpu_clock = cpu_clock  # the process's CPU time (every thread): what the ticks cost the world
        self._cpu_at_first_tick: float | None = None
        self._ticking_cpu_s: float | None = None  # from the first tick to the end
        self._answers = AnswerBudget(defaults.ANSWERS_PER_SECOND, clock)
        self.rejoin_timeout = settings.join_timeout if settings.rejoin_timeout is None else settings.rejoin_timeout
        self.started = clock()
        self.first_tick_at: float | None = None  # seconds from start-up to the first tick
        self.first_tick_epoch: float | None = None
        self.trails: list[np.ndarray] = [self.world.robot_positions.copy()]
        self._stop: Outcome | None = None
        self._join_deadline = self.started + settings.join_timeout
        self._next_status = self.started
        self._next_progress = self.started + defaults.PROGRESS_EVERY
        self._paused_since: float | None = None
        self._driven = 0  # active robots with a joined agent: the run ticks while there is one
        self._tick_open = False
        self._pending: set[str] = set()  # lockstep: driven robots whose command for the open tick has not come
        self._waiting_at_end: list[str] = []  # those of them when the run ended
        self._commands: dict[str, tuple[float, float] | VelocityCommand] = {}
        self._stepped_with: set[str] = set()  # the robots the last step moved by a command
        self._tick_started = self._deadline = self._published_at = 0.0
        self._debug_frames: dict[str, bytes] = {}  # robot -> debug attachment of its accepted command
        self._senses = SenseEncoder(self.world.robot_ids, [r.target for r in scenario.robots], self.world.obstacle_ids)
        self._sense_keys = [self.keys.sense(rid) for rid in self.world.robot_ids]
        self._command_robots = {self.keys.cmd(rid): rid for rid in self.world.robot_ids}
        self._status_pub = lambda payload: send(self.keys.status, payload, None, True)

    # -- inputs ----------------------------------------------------------------------------------------------------

    def handle(self, event: Any) -> None:
        if isinstance(event, CommandArrived):
            self._on_command(event)
        elif isinstance(event, JoinAsked):
            event.reply(self._on_join(event))
        elif isinstance(event, LivelinessChanged):
            self._on_liveliness(event)
        elif isinstance(event, InfoAsked):
            event.reply(encode(self.info_message()))
        elif isinstance(event, RecorderSeen):
            self.recorder_present = event.present
        elif isinstance(event, StopAsked):
            self._stop = Outcome(event.reason)
        else:
            raise TypeError(f"unknown event {type(event).__name__}")

    def _on_join(self, event: JoinAsked) -> bytes:
        robot = self.keys.robot_of(event.key, "join")
        try:
            if robot == UNKNOWN_ROBOT:
                raise ProtocolError(
                    f"a join must be asked on {self.keys.join('<robot id>')}, not on {event.key[:200]!r}"
                )
            if isinstance(event.payload, int):
                raise ProtocolError(too_large(event.payload))
            request = decode(event.payload, Join)
            if request.robot != robot:
                raise ProtocolError(f"field 'robot' is {request.robot!r} but the key names {robot!r}")
            return encode(self._accept_join(robot, request))
        except ProtocolError as exc:
            return encode(self._reject(str(exc), robot=robot, key=event.key))

    def _accept_join(self, robot: str, request: Join) -> JoinOk:
        if robot in self.drivers and self.phase == Phase.ENDED:
            raise ProtocolError("the run has ended")
        status = self.world.stats[robot].status if robot in self.world.stats else RobotStatus.ACTIVE
        token, granted, change = self.admission.admit(robot, request, status)
        if change is Change.REJOINS:
            self._rejoin(robot, self.drivers[robot].pid)
        if granted:
            self._recount()
        return self._join_ok(robot, token)

    def _rejoin(self, robot: str, pid: int | None) -> None:
        """A lost or absent robot's agent is back: the robot continues from where its body is now."""
        self.world.rejoin_robot(robot)
        self.drivers[robot].rejoin_ticks.append(self.world.tick)
        self._log(f"{robot} rejoined{pid_note(pid)} at tick {self.world.tick}")

    def _join_ok(self, robot: str, token: str) -> JoinOk:
        settings = self.settings
        return join_ok_message(
            self.scenario, self.world, run_id=settings.run_id, seed=self.seed, mode=settings.mode,
            step_timeout=settings.step_timeout, tick_period=settings.tick_period, robot=robot, token=token,
        )  # fmt: skip

    def _on_liveliness(self, event: LivelinessChanged) -> None:
        robot = self.keys.robot_of(event.key, "alive")
        if robot not in self.drivers:
            return
        change = self.admission.liveliness(robot, event.present, self.world.stats[robot].status)
        if change is Change.REJOINS:
            self._rejoin(robot, self.drivers[robot].pid)
            self._recount()
        elif change is Change.GONE:
            self._pending.discard(robot)
            self.drivers[robot].lost_ticks.append(self.world.tick)
            if self.world.active[self.world.index_of(robot)]:
                self.world.remove_robot(robot, RobotStatus.LOST)
                self._log(f"{robot} lost (its agent's session ended) at tick {self.world.tick}")
            self._recount()

    def command_robot(self, key: str) -> str:
        """``keys.robot_of(key, "cmd")``, in one lookup for the run's own robots' keys (a thousand a tick)."""
        return self._command_robots.get(key) or self.keys.robot_of(key, "cmd")

    def _on_command(self, event: CommandArrived) -> None:
        """Apply a command if it is valid. Its attachment (the agent's planning data, unread here) goes out with the
        next ``state`` only if the command itself was accepted."""
        robot = self.command_robot(event.key)
        try:
            if robot not in self.drivers:
                raise ProtocolError(f"no robot {robot!r} in this run")
            if isinstance(event.payload, int):
                raise ProtocolError(too_large(event.payload))
            command = decode(event.payload, Cmd)
            if not self.admission.holds_token(robot, command.token):
                raise ProtocolError(f"field 'token' is not robot {robot}'s join token: join first")
            i = self.world.index_of(robot)
            if not self.world.active[i]:
                raise ProtocolError(f"robot {robot!r} is {self.world.stats[robot].status}; commands are ignored")
            if self.phase != Phase.RUNNING:
                raise ProtocolError("the run has not started yet")
            tick, now = int(command.tick), self.world.tick
            on_time = tick == now or (self.settings.mode == Mode.REALTIME and tick == now - 1)
            if not on_time:
                when = "stale" if tick < now else "future"
                raise ProtocolError(f"field 'tick' is {tick} but the world is at tick {now} ({when})")
            if tick < now and robot in self._stepped_with:
                # planned from where the robot stood at that tick, but another (late) command moved it since: from
                # here the path was never checked (a lagging link made robots touch obstacles so), so it holds
                self._reject(
                    f"field 'tick' is {tick} but the world is at tick {now} (late, and the robot has moved since: "
                    "it holds)",
                    robot=robot,
                    key=event.key,
                    severity=Severity.WARNING,
                )
                return
            if command.velocity is not UNSET:
                self._commands[robot] = VelocityCommand(float(command.velocity.v), float(command.velocity.omega))
            else:
                waypoint = command.waypoint
                x, y = self.world.robot_positions[i].tolist()
                reach = math.hypot(waypoint[0] - x, waypoint[1] - y)
                step = self.world.moving_steps[i]
                if reach > step * (1 + STEP_TOLERANCE) + 1e-9:
                    self._reject(
                        f"waypoint is {reach:.3f} m away, beyond the moving step {step:g} m: clipped to it",
                        robot=robot,
                        key=event.key,
                        severity=Severity.WARNING,
                    )
                self._commands[robot] = waypoint
            self._pending.discard(robot)
            self.drivers[robot].last_command_tick = tick
            if isinstance(command.plan_ms, float | int):
                self.timing.plan_ms.append(float(command.plan_ms))
            if isinstance(event.attachment, int):
                reason = f"{too_large(event.attachment, 'debug attachment')}: not passed on"
                self._reject(reason, robot=robot, key=event.key, severity=Severity.WARNING)
            elif event.attachment is not None:
                self._debug_frames[robot] = event.attachment
        except ProtocolError as exc:
            self._reject(str(exc), robot=robot, key=event.key)

    # -- time ------------------------------------------------------------------------------------------------------

    def advance(self) -> float | None:
        """Do everything that is due now; the clock time at which something is due next, or None once ended."""
        if self._answers.due(self._clock()):
            self._say_unanswered()
        while True:
            now = self._clock()
            if self.phase == Phase.ENDED:
                return None
            if self._stop is not None:
                self._end(self._stop)
            elif self.phase == Phase.WAITING:
                due = self._wait_for_joins(now)
                if due is not None:
                    return due
            elif self._tick_open:
                if not self._tick_done(now):
                    return self._deadline
                self._close_tick(now)
            elif self.world.done:
                self._end(self.world.outcome)
            elif not self._driven:
                due = self._pause(now)
                if due is not None:
                    return due
            else:
                self._open_tick(now)

    def _wait_for_joins(self, now: float) -> float | None:
        recorder_ready = self.recorder_present or not self.settings.wait_for_recorder
        if recorder_ready and self.admission.all_present():
            self._start()
            return None
        if now >= self._join_deadline:
            absent = self.admission.missing()
            if len(absent) == len(self.drivers):
                self._log(f"no agent joined within {self.settings.join_timeout:g} s")
                for rid in absent:  # the report says what happened to each: nobody drove it
                    self.world.remove_robot(rid, RobotStatus.ABSENT)
                self._end(Outcome.NO_AGENTS)
                return None
            self._log(f"starting without {', '.join(absent[:20])}: not joined within {self.settings.join_timeout:g} s")
            for rid in absent:
                self.world.remove_robot(rid, RobotStatus.ABSENT)
            self._start()
            return None
        if now >= self._next_status:
            self._status_pub(encode(self.status_message()))
            self._next_status = now + defaults.STATUS_EVERY
        return min(self._join_deadline, self._next_status)

    def _start(self) -> None:
        self.phase = Phase.RUNNING
        self._recount()
        self._log(f"running: {len(self.admission.granted())} of {len(self.drivers)} robot(s) joined")
        self._status_pub(encode(self.status_message()))
        self._publish_state(self.world.events + self.world.take_interim_events())  # tick 0, before any move

    def _pause(self, now: float) -> float | None:
        """Nobody left to move but a lost robot's agent may come back: no tick passes until one does."""
        if self._paused_since is None:
            self._paused_since = now
            lost = [r for r, s in self.world.stats.items() if s.status == RobotStatus.LOST]
            self._log(
                f"no robot is driven at tick {self.world.tick} (lost: {', '.join(lost[:20])}); "
                f"waiting up to {self.rejoin_timeout:g} s for an agent to rejoin"
            )
        if now - self._paused_since >= self.rejoin_timeout:
            self._log(f"no agent rejoined within {self.rejoin_timeout:g} s; ending the run")
            self._end(Outcome.INCOMPLETE if self.world.any_finished else Outcome.NO_AGENTS)
            return None
        return self._paused_since + self.rejoin_timeout

    def _open_tick(self, now: float) -> None:
        self._paused_since = None
        if self.first_tick_at is None:
            self.first_tick_at = now - self.started
            self.first_tick_epoch = time.time()
            self._cpu_at_first_tick = self._cpu_clock()
        if now >= self._next_progress:
            self._next_progress = now + defaults.PROGRESS_EVERY
            caught = sum(1 for s in self.world.stats.values() if s.caught)
            contacts = collision_totals(self.world.stats)
            self._log(
                f"tick {self.world.tick}/{self.scenario.max_ticks}: {caught} of {len(self.drivers)} robot(s) caught, "
                f"collisions: {contacts['obstacle']} with obstacles, {contacts['robot']} between robots"
            )
        self._tick_open = True
        self._tick_started = now
        self._commands = {}
        ids = self.world.robot_ids
        robots = np.flatnonzero(self.world.active & self.admission.joined).tolist()
        senses = self._senses.encode(self.world.views(), robots, self.settings.tick_deadline)
        for i, payload in zip(robots, senses):
            self._send(self._sense_keys[i], payload, None, False)
        self._pending = {ids[i] for i in robots}
        deadline = self.settings.tick_deadline
        self._published_at = self._clock()
        self._deadline = self._published_at + deadline

    def _tick_done(self, now: float) -> bool:
        if not self._driven:
            return True  # the last driven robot was lost during the tick
        if self.settings.mode == Mode.LOCKSTEP and not self._pending:
            return True
        return now >= self._deadline

    def _close_tick(self, now: float) -> None:
        self._tick_open = False
        if not self._driven:
            return  # not stepped: the run pauses at this tick (its sense goes out again after a rejoin)
        self._stepped_with = set(self._commands)
        events = self.world.step(self._commands)
        stepped = self._clock()
        if self.settings.trajectories:
            self.trails.append(self.world.robot_positions.copy())
        self._publish_state(events)
        self._recount()
        self.timing.publish_s.append((self._published_at - self._tick_started) + (self._clock() - stepped))
        self.timing.wait_s.append(now - self._published_at)
        self.timing.step_s.append(stepped - now)
        self.timing.tick_s.append(self._clock() - self._tick_started)

    def _recount(self) -> None:
        self._driven = int(np.count_nonzero(self.world.active & self.admission.joined))

    def _end(self, outcome: Outcome) -> None:
        if self._cpu_at_first_tick is not None:
            self._ticking_cpu_s = self._cpu_clock() - self._cpu_at_first_tick
        self.phase = Phase.ENDED
        self.outcome = Outcome(outcome)
        self._waiting_at_end = sorted(self._pending) if self._tick_open else []
        self._tick_open = False
        self._status_pub(encode(self.status_message()))

    # -- output ----------------------------------------------------------------------------------------------------

    def _publish_state(self, events) -> None:
        frames, self._debug_frames = self._debug_frames, {}
        attachment = pack_debug_frames(frames) if frames else None
        self._send(self.keys.state, encode(state_from_world(self.world, events)), attachment, False)

    def _reject(self, reason: str, *, robot: str, key: str, severity: Severity = Severity.ERROR) -> Error:
        """Answer a rejected input on errors/<robot>; beyond ANSWERS_PER_SECOND a second, only count it (a flood
        of bad input must not cost the world, or its network, one answer each)."""
        message = Error(
            severity=severity, robot=robot[:64], key=str(key)[:256], tick=self.world.tick, reason=reason[:512]
        )
        if severity == Severity.ERROR:
            self.counters.errors_sent += 1
            if robot in self.drivers:
                self.drivers[robot].last_rejection = message.reason
        else:
            self.counters.warnings_sent += 1
        if self._answers.take(robot):
            self._send(self.keys.errors(robot), encode(message), None, True)
        return message

    def _say_unanswered(self) -> None:
        """Once a second, one answer per robot for what was rejected or dropped without one."""
        for robot, (unanswered, dropped) in self._answers.roll(self.dropped.take_counts()).items():
            parts = []
            if unanswered:
                parts.append(f"{unanswered} more input(s) rejected without an answer each")
            if dropped:
                parts.append(f"{dropped} input(s) dropped unread (over {defaults.INPUTS_PER_SECOND} per second)")
            limit = f"answers are limited to {defaults.ANSWERS_PER_SECOND} per second per robot"
            reason = f"in the last second: {'; '.join(parts)} ({limit})"
            message = Error(
                severity=Severity.ERROR,
                robot=robot[:64],
                key=self.keys.every("cmd"),
                tick=self.world.tick,
                reason=reason,
            )
            self._send(self.keys.errors(robot), encode(message), None, True)
            self.counters.unanswered += unanswered
            self.counters.dropped_unread += dropped

    def fail(self) -> Outcome:
        """End the run as an error (the process running it hit a fault of its own)."""
        if self.phase != Phase.ENDED:
            self._end(Outcome.ERROR)
        return Outcome.ERROR

    def internal_error(self, kind: str, *, key: str) -> Error:
        """Said on the errors key when handling an input failed on a fault of ours (the input is dropped)."""
        return self._reject(f"internal error while handling this input: {kind}", robot=UNKNOWN_ROBOT, key=key)

    def status_message(self) -> Status:
        return Status(
            phase=self.phase,
            tick=self.world.tick,
            max_ticks=self.scenario.max_ticks,
            joined=self.admission.granted(),
            robots=sorted(self.drivers),
            outcome=self.outcome if self.phase == Phase.ENDED else UNSET,
        )

    def info_message(self) -> Info:
        return info_message(
            self.scenario, self.world, run_id=self.settings.run_id, seed=self.seed, mode=self.settings.mode
        )

    def report(self) -> dict[str, Any]:
        """The run's report (``--report``): outcome, every robot's record and agent, collisions, timing."""
        head = {
            "scenario": self.scenario.name,
            "source": self.scenario.source,
            "run_id": self.settings.run_id,
            "seed": self.seed,
            "mode": str(self.settings.mode),
            "ticks": self.world.tick,
            "outcome": str(self.outcome or Outcome.ERROR),
            "world_pid": os.getpid(),
            # the robots whose command for the open tick had not come when the run ended (lockstep)
            "waiting_for": self._waiting_at_end,
        }
        times = {
            "startup_s": self.first_tick_at,
            "first_tick_epoch": self.first_tick_epoch,
            "wall_s": self._clock() - self.started,
            "ticking_cpu_s": self._ticking_cpu_s,
        }
        trails = self.trails if self.settings.trajectories else None
        return run_report(
            self.world, self.drivers, head=head, counters=self.counters, timing=self.timing, times=times, trails=trails
        )
