"""The world process: owns ground truth, steps the pure core, talks Zenoh. One loop, no numerics of its own.

Zenoh callbacks run on Zenoh's threads; they only put what arrived into an inbox. Everything else —
decoding, validation, stepping, publishing — happens on the main thread, so a hostile payload can cost at
most one rejected message, never the world's state or its life.
"""

from __future__ import annotations

import json
import os
import queue
import secrets
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarm import protocol
from swarm.config import to_table
from swarm.core.scenario import Scenario
from swarm.core.world import World
from swarm.process.net import close_session, open_session, stop_signals, world_config
from swarm.protocol import Keys, ProtocolError, encode

__all__ = ["WorldOptions", "WorldServer"]

PROGRESS_EVERY = 5.0  # seconds between progress lines on stderr during a long run


def _bounded(data) -> bytes | int:
    """The bytes of a received payload or attachment, or just its size if it is over the limit (an oversized
    input is refused without copying it out of Zenoh's buffer into Python)."""
    size = len(data)
    return data.to_bytes() if size <= protocol.MAX_PAYLOAD else size


@dataclass(frozen=True)
class WorldOptions:
    listen: str
    run_id: str
    mode: str = "lockstep"  # lockstep | realtime
    tick_period: float = 0.1  # realtime: seconds per tick
    step_timeout: float = 2.0  # lockstep: seconds to wait for every live robot's command
    join_timeout: float = 30.0  # seconds to wait for every robot to join before starting without the absent ones
    rejoin_timeout: float | None = (
        None  # seconds a run with no driven robot waits for a lost one's agent (None: join_timeout)
    )
    report: str | None = None
    trajectories: bool = False
    zenoh_config: str | None = None
    wait_for_recorder: bool = False  # do not start before a recorder's liveliness token is present
    connect: tuple[str, ...] = ()  # other Zenoh nodes (a router, another world) to connect to


@dataclass
class Driver:
    """Who drives a robot: the agent that joined, its token and pid."""

    token: str | None = None
    pid: int | None = None
    agent: str = ""
    alive: bool = False  # its liveliness token is present
    joins: int = 0
    lost_at: list[float] = field(default_factory=list)  # wall-clock times (epoch s) the world noticed it gone


@dataclass
class Timing:
    tick_s: list[float] = field(default_factory=list)
    wait_s: list[float] = field(default_factory=list)
    step_s: list[float] = field(default_factory=list)
    publish_s: list[float] = field(default_factory=list)
    plan_ms: list[float] = field(default_factory=list)

    @staticmethod
    def _ms(values: list[float], scale: float = 1e3) -> dict[str, float] | None:
        if not values:
            return None
        a = np.asarray(values) * scale
        return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "mean": float(a.mean())}

    def summary(self) -> dict[str, Any]:
        total = sum(self.tick_s)
        return {
            "ticks_per_s": len(self.tick_s) / total if total > 0 else None,
            "tick_ms": self._ms(self.tick_s),
            "wait_ms": self._ms(self.wait_s),
            "step_ms": self._ms(self.step_s),
            "publish_ms": self._ms(self.publish_s),
            "agent_plan_ms": self._ms(self.plan_ms, 1.0),
        }


class WorldServer:
    def __init__(self, scenario: Scenario, seed: int, options: WorldOptions):
        self.scenario = scenario
        self.seed = seed
        self.options = options
        self.keys = Keys(options.run_id)
        self.world = World(scenario)
        self.drivers = {rid: Driver() for rid in self.world.robot_ids}
        self.inbox: queue.SimpleQueue = queue.SimpleQueue()
        self.phase = "waiting"
        self.stop_reason: str | None = None
        self.commands: dict[str, np.ndarray] = {}
        self.timing = Timing()
        self.started = time.monotonic()
        self.first_tick_at: float | None = None
        self.first_tick_epoch: float | None = None
        self.trails: list[np.ndarray] = [self.world.robot_positions.copy()]
        self.errors_sent = 0
        self.warnings_sent = 0
        self.session = None
        self._publishers: dict[str, Any] = {}
        self.recorder_present = False
        self.rejoin_timeout = options.join_timeout if options.rejoin_timeout is None else options.rejoin_timeout
        self.debug_frames: dict[
            str, bytes
        ] = {}  # robot -> debug attachment of its accepted command, until the next state

    # -- lifecycle -------------------------------------------------------------------------------------------------

    def request_stop(self, reason: str) -> None:
        self.stop_reason = reason

    def serve(self) -> int:
        """Run to the end; returns the process exit code."""
        import zenoh

        self.session = open_session(
            lambda: world_config(self.options.listen, self.options.zenoh_config, self.options.connect)
        )
        entities = []
        outcome = "error"
        try:
            entities.append(self.session.liveliness().declare_token(self.keys.world_alive))
            entities.append(self.session.declare_queryable(self.keys.all_join, lambda q: self.inbox.put(("join", q))))
            entities.append(self.session.declare_subscriber(self.keys.all_cmd, self._on_cmd))
            entities.append(
                self.session.liveliness().declare_subscriber(self.keys.all_alive, self._on_alive, history=True)
            )
            entities.append(self.session.declare_queryable(self.keys.info, lambda q: self.inbox.put(("info", q))))
            if self.options.wait_for_recorder:
                entities.append(
                    self.session.liveliness().declare_subscriber(
                        self.keys.recorder_alive,
                        lambda s: self.inbox.put(("recorder", str(s.key_expr), s.kind == zenoh.SampleKind.PUT)),
                        history=True,
                    )
                )
            self._log(
                f"listening on {self.options.listen}, run id {self.options.run_id}, {len(self.drivers)} "
                f"robot(s), {self.options.mode}"
            )
            outcome = self._run()
            return 0 if outcome in ("caught", "timeout", "incomplete") else 1
        except Exception as exc:  # the world must report, not vanish
            self._log(f"internal error: {type(exc).__name__}: {exc}")
            outcome = "error"
            raise
        finally:
            self.phase = "ended"
            try:
                self._publish(self.keys.status, self._status_message(outcome))
                self._write_report(outcome)
            finally:
                close_session(self.session, entities)

    def _run(self) -> str:
        if not self._wait_for_joins():
            return self.stop_reason or "no_agents"
        self.phase = "running"
        self._log(f"running: {sum(1 for d in self.drivers.values() if d.token)} of {len(self.drivers)} robot(s) joined")
        self._publish(self.keys.status, self._status_message(None))
        self._publish_state(self.world.events + self.world.take_interim_events())  # tick 0
        paused_since = None
        next_progress = time.monotonic() + PROGRESS_EVERY
        while not self.world.done:
            if time.monotonic() >= next_progress:
                next_progress += PROGRESS_EVERY
                caught = sum(1 for s in self.world.stats.values() if s.caught)
                self._log(
                    f"tick {self.world.tick}/{self.scenario.max_ticks}: {caught} of {len(self.drivers)} "
                    "robot(s) caught, "
                    f"{sum(s.collisions_obstacle for s in self.world.stats.values())} obstacle collision(s)"
                )
            if self.stop_reason:
                return self.stop_reason
            if not self._any_active_robot_driven():
                # nobody to move (every robot left is lost): the world does not tick until an agent rejoins
                now = time.monotonic()
                if paused_since is None:
                    paused_since = now
                    lost = [r for r, s in self.world.stats.items() if s.status == "lost"]
                    self._log(
                        f"no robot is driven at tick {self.world.tick} (lost: {', '.join(lost)}); waiting up to "
                        f"{self.rejoin_timeout:g} s for an agent to rejoin"
                    )
                if now - paused_since >= self.rejoin_timeout:
                    outcome = "incomplete" if self.world.any_finished else "no_agents"
                    self._log(f"no agent rejoined within {self.rejoin_timeout:g} s; ending the run")
                    return outcome
                self._handle_inbox(min(0.1, paused_since + self.rejoin_timeout - now))
                continue
            paused_since = None
            self._tick()
        return self.world.outcome or "ended"

    # -- joining ---------------------------------------------------------------------------------------------------

    def _wait_for_joins(self) -> bool:
        deadline = time.monotonic() + self.options.join_timeout
        next_status = 0.0
        while not self.stop_reason:
            now = time.monotonic()
            recorder_ready = self.recorder_present or not self.options.wait_for_recorder
            if recorder_ready and all(d.token and d.alive for d in self.drivers.values()):
                return True
            if now >= deadline:
                absent = [rid for rid, d in self.drivers.items() if not (d.token and d.alive)]
                if len(absent) == len(self.drivers):
                    self._log(f"no agent joined within {self.options.join_timeout:g} s")
                    return False
                self._log(f"starting without {', '.join(absent)}: not joined within {self.options.join_timeout:g} s")
                for rid in absent:
                    self.world.remove_robot(rid, "absent")
                return True
            if now >= next_status:
                self._publish(self.keys.status, self._status_message(None))
                next_status = now + 0.5
            self._handle_inbox(min(deadline, next_status) - now)
        return False

    def _on_join(self, query) -> None:
        key = str(query.key_expr)
        robot = self.keys.robot_of(key)
        try:
            if robot == protocol.UNKNOWN_ROBOT:
                raise ProtocolError(f"a join must be asked on {self.keys.join('<robot id>')}, not on {key[:200]!r}")
            request = protocol.parse_join_request(
                query.payload.to_bytes() if query.payload is not None else None, robot
            )
            reply = self._accept_join(robot, request)
        except ProtocolError as exc:
            reply = self._reject(str(exc), robot=robot, key=key)
        query.reply(key, encode(reply))

    def _accept_join(self, robot: str, request: dict[str, Any]) -> dict[str, Any]:
        if robot not in self.drivers:
            raise ProtocolError(f"no robot {robot!r} in this run (robots: {', '.join(self.drivers)})")
        if self.phase == "ended":
            raise ProtocolError("the run has ended")
        driver = self.drivers[robot]
        stats = self.world.stats[robot]
        if driver.token and driver.alive:
            raise ProtocolError(f"robot {robot!r} is already driven by an agent (pid {driver.pid})")
        if stats.status in ("caught", "done"):
            raise ProtocolError(f"robot {robot!r} has finished ({stats.status})")
        if stats.status in ("lost", "absent"):
            self.world.rejoin_robot(robot)
            self._log(f"{robot} rejoined (pid {request['pid']}) at tick {self.world.tick}")
        driver.token = secrets.token_hex(16)
        driver.pid = request["pid"]
        driver.agent = request["agent"]
        driver.joins += 1
        spec = self.scenario.robot(robot)
        return {
            "v": protocol.PROTOCOL_VERSION,
            "type": "join_ok",
            "run_id": self.options.run_id,
            "token": driver.token,
            "seed": self.seed,
            "tick": self.world.tick,
            "dt": self.scenario.dt,
            "bounds": list(self.scenario.bounds),
            "max_ticks": self.scenario.max_ticks,
            "mode": self.options.mode,
            "step_timeout": self.options.step_timeout,
            "tick_period": self.options.tick_period,
            "robot": {
                "id": spec.id,
                "start": list(spec.start),
                "radius": spec.radius,
                "sensor_range": spec.sensor_range,
                "moving_step": spec.moving_step,
                "target": spec.target,
                "planner": {"name": spec.planner, **to_table(spec.planner_params)},
            },
        }

    def _on_alive(self, sample) -> None:
        import zenoh

        self.inbox.put(("alive", str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT))

    def _set_alive(self, key: str, present: bool) -> None:
        robot = self.keys.robot_of(key)
        driver = self.drivers.get(robot)
        if driver is None:
            return
        driver.alive = present
        if not present and driver.token:
            driver.token = None  # its commands are no longer accepted; a restarted agent must join again
            driver.lost_at.append(time.time())
            if self.world.active[self.world.index_of(robot)]:
                self.world.remove_robot(robot, "lost")
                self._log(f"{robot} lost (its agent's session ended) at tick {self.world.tick}")

    # -- commands --------------------------------------------------------------------------------------------------

    def _on_cmd(self, sample) -> None:
        attachment = sample.attachment
        self.inbox.put(
            (
                "cmd",
                str(sample.key_expr),
                _bounded(sample.payload),
                None if attachment is None else _bounded(attachment),
            )
        )

    def _accept_command(self, key: str, payload: bytes | int, debug: bytes | int | None = None) -> None:
        """Apply a command if it is valid; its attachment (the agent's planning data, unread here) is passed on
        with the next ``state`` only if the command itself was accepted. An int is the size of an input too large
        to have been copied."""
        robot = self.keys.robot_of(key)
        try:
            if robot not in self.drivers:
                raise ProtocolError(f"no robot {robot!r} in this run")
            if isinstance(payload, int):
                raise ProtocolError(protocol.too_large(payload))
            command = protocol.parse_command(payload)
            driver = self.drivers[robot]
            if not driver.token or not secrets.compare_digest(command["token"], driver.token):
                raise ProtocolError(f"field 'token' is not robot {robot!r}'s join token: join first")
            i = self.world.index_of(robot)
            if not self.world.active[i]:
                raise ProtocolError(f"robot {robot!r} is {self.world.stats[robot].status}; commands are ignored")
            if self.phase != "running":
                raise ProtocolError("the run has not started yet")
            tick, now = command["tick"], self.world.tick
            on_time = tick == now or (self.options.mode == "realtime" and tick == now - 1)
            if not on_time:
                raise ProtocolError(
                    f"field 'tick' is {tick} but the world is at tick {now} ({'stale' if tick < now else 'future'})"
                )
            waypoint = np.array(command["waypoint"])
            reach = float(np.hypot(*(waypoint - self.world.robot_positions[i])))
            step = self.world.moving_steps[i]
            if reach > step * (1 + 1e-6) + 1e-9:
                self._reject(
                    f"waypoint is {reach:.3f} m away, beyond the moving step {step:g} m: clipped to it",
                    robot=robot,
                    key=key,
                    severity="warning",
                )
            self.commands[robot] = waypoint
            if "plan_ms" in command:
                self.timing.plan_ms.append(command["plan_ms"])
            if isinstance(debug, int):
                self._reject(
                    f"{protocol.too_large(debug, 'debug attachment')}: not passed on",
                    robot=robot,
                    key=key,
                    severity="warning",
                )
            elif debug is not None:
                self.debug_frames[robot] = debug
        except ProtocolError as exc:
            self._reject(str(exc), robot=robot, key=key)

    # -- the tick --------------------------------------------------------------------------------------------------

    def _tick(self) -> None:
        started = time.monotonic()
        if self.first_tick_at is None:
            self.first_tick_at = started - self.started
            self.first_tick_epoch = time.time()
        tick = self.world.tick
        self.commands = {}
        deadline_s = self.options.step_timeout if self.options.mode == "lockstep" else self.options.tick_period
        for i, robot in enumerate(self.world.robot_ids):
            if self.world.active[i] and self.drivers[robot].token:
                observation = self.world.observe(robot)
                spec = self.scenario.robots[i]
                self._publish(
                    self.keys.sense(robot),
                    protocol.sense_message(observation, target_id=spec.target, deadline=deadline_s),
                )
        published = time.monotonic()
        deadline = started + deadline_s
        if self.options.mode == "lockstep":
            while not self.stop_reason:
                waiting = [
                    r
                    for i, r in enumerate(self.world.robot_ids)
                    if self.world.active[i] and self.drivers[r].token and r not in self.commands
                ]
                remaining = deadline - time.monotonic()
                if not waiting or remaining <= 0:
                    break
                self._handle_inbox(remaining, stop_when_idle=False, max_items=1)
        else:
            while not self.stop_reason and time.monotonic() < deadline:
                self._handle_inbox(deadline - time.monotonic(), max_items=1)
        if self.stop_reason or not self._any_active_robot_driven():
            return  # the last driven robot was lost during the wait: this tick is not stepped (see _run)
        waited = time.monotonic()
        assert self.world.tick == tick
        events = self.world.step(self.commands)
        stepped = time.monotonic()
        if self.options.trajectories:
            self.trails.append(self.world.robot_positions.copy())
        self._publish_state(events)
        self.timing.publish_s.append((published - started) + (time.monotonic() - stepped))
        self.timing.wait_s.append(waited - published)
        self.timing.step_s.append(stepped - waited)
        self.timing.tick_s.append(time.monotonic() - started)

    def _handle_inbox(self, timeout: float, *, stop_when_idle: bool = True, max_items: int | None = None) -> None:
        """Handle what arrived; block up to ``timeout`` for the first item."""
        handled = 0
        block = True
        while max_items is None or handled < max_items:
            try:
                item = self.inbox.get(timeout=max(timeout, 0.0)) if block else self.inbox.get_nowait()
            except queue.Empty:
                return
            block = False
            handled += 1
            try:
                kind = item[0]
                if kind == "cmd":
                    self._accept_command(item[1], item[2], item[3])
                elif kind == "join":
                    self._on_join(item[1])
                elif kind == "alive":
                    self._set_alive(item[1], item[2])
                elif kind == "info":
                    item[1].reply(self.keys.info, encode(self._info_message()))
                elif kind == "recorder":
                    self.recorder_present = item[2]
            except Exception as exc:
                self._log(f"error while handling a {item[0]} message: {type(exc).__name__}: {exc}")
                self._reject(
                    f"internal error while handling this message: {type(exc).__name__}",
                    robot=protocol.UNKNOWN_ROBOT,
                    key=str(item[1])[:200],
                )

    # -- output ----------------------------------------------------------------------------------------------------

    def _publish_state(self, events) -> None:
        frames, self.debug_frames = self.debug_frames, {}
        self._publish(
            self.keys.state,
            self._state_message(events),
            attachment=protocol.pack_debug_frames(frames) if frames else None,
        )

    def _publish(self, key: str, message: dict[str, Any], attachment: bytes | None = None) -> None:
        import zenoh

        publisher = self._publishers.get(key)
        if publisher is None:
            # errors and the status must reach their reader: block rather than drop under a burst
            block = key == self.keys.status or "/errors/" in key
            publisher = self.session.declare_publisher(
                key,
                encoding=zenoh.Encoding.APPLICATION_JSON,
                congestion_control=zenoh.CongestionControl.BLOCK if block else zenoh.CongestionControl.DROP,
            )
            self._publishers[key] = publisher
        publisher.put(encode(message), attachment=attachment)

    def _reject(self, reason: str, *, robot: str, key: str, severity: str = "error") -> dict[str, Any]:
        message = protocol.error_message(reason, robot=robot, key=key, tick=self.world.tick, severity=severity)
        if severity == "error":
            self.errors_sent += 1
        else:
            self.warnings_sent += 1
        self._publish(self.keys.errors(robot), message)
        return message

    def _status_message(self, outcome: str | None) -> dict[str, Any]:
        message = {
            "v": protocol.PROTOCOL_VERSION,
            "type": "status",
            "phase": self.phase,
            "tick": self.world.tick,
            "max_ticks": self.scenario.max_ticks,
            "joined": sorted(r for r, d in self.drivers.items() if d.token),
            "robots": sorted(self.drivers),
        }
        if self.phase == "ended":
            message["outcome"] = outcome
        return message

    def _info_message(self) -> dict[str, Any]:
        s = self.scenario
        return {
            "v": protocol.PROTOCOL_VERSION,
            "type": "info",
            "run_id": self.options.run_id,
            "scenario": s.name,
            "seed": self.seed,
            "dt": s.dt,
            "bounds": list(s.bounds),
            "max_ticks": s.max_ticks,
            "mode": self.options.mode,
            "robots": [
                {
                    "id": r.id,
                    "start": list(r.start),
                    "radius": r.radius,
                    "sensor_range": r.sensor_range,
                    "moving_step": r.moving_step,
                    "target": r.target,
                    "planner": r.planner,
                }
                for r in s.robots
            ],
            "obstacles": [{"id": o.id, "radius": o.radius} for o in s.obstacles],
            "targets": [{"id": t.id} for t in s.targets],
        }

    def _state_message(self, events) -> dict[str, Any]:
        w = self.world
        detected = w.detected_obstacle_mask()
        return {
            "v": protocol.PROTOCOL_VERSION,
            "type": "state",
            "tick": w.tick,
            "time": w.time,
            "robots": [
                {
                    "id": rid,
                    "position": [float(p[0]), float(p[1])],
                    "radius": float(r),
                    "status": w.stats[rid].status,
                    "clearance": float(c) if np.isfinite(c) else None,
                    "target_distance": float(d) if np.isfinite(d) else None,
                }
                for rid, p, r, c, d in zip(
                    w.robot_ids, w.robot_positions, w.robot_radii, w.clearance_now, w.target_distance_now
                )
            ],
            "obstacles": [
                {
                    "id": oid,
                    "position": [float(p[0]), float(p[1])],
                    "radius": float(r),
                    "detected_by": [w.robot_ids[k] for k in np.flatnonzero(detected[:, j])],
                }
                for j, (oid, p, r) in enumerate(zip(w.obstacle_ids, w.obstacle_positions, w.obstacle_radii))
            ],
            "targets": [
                {"id": tid, "position": [float(p[0]), float(p[1])], "caught": bool(c)}
                for tid, p, c in zip(w.target_ids, w.target_positions, w.target_caught)
            ],
            "events": [{"kind": e.kind, "robot": e.robot, "other": e.other, "detail": e.detail} for e in events],
        }

    def _any_active_robot_driven(self) -> bool:
        return any(self.world.active[i] and self.drivers[r].token for i, r in enumerate(self.world.robot_ids))

    def report(self, outcome: str) -> dict[str, Any]:
        w = self.world
        robots = []
        for rid in w.robot_ids:
            s, d = w.stats[rid], self.drivers[rid]
            entry = {
                "id": rid,
                "pid": d.pid,
                "agent": d.agent,
                "joins": d.joins,
                "caught": s.caught,
                "catch_tick": s.catch_tick,
                "steps": s.steps,
                "path_length": s.path_length,
                "collisions": s.collisions_obstacle + s.collisions_robot,
                "collisions_obstacle": s.collisions_obstacle,
                "collisions_robot": s.collisions_robot,
                "min_clearance": s.min_clearance if np.isfinite(s.min_clearance) else None,
                "missed_ticks": s.missed_ticks,
                "status": s.status,
                "lost_at": d.lost_at,
                "detected": sorted(s.detected),
            }
            robots.append(entry)
        report = {
            "scenario": self.scenario.name,
            "source": self.scenario.source,
            "run_id": self.options.run_id,
            "seed": self.seed,
            "mode": self.options.mode,
            "ticks": w.tick,
            "outcome": outcome,
            "world_pid": os.getpid(),
            "robots": robots,
            "collisions": {
                "obstacle": sum(s.collisions_obstacle for s in w.stats.values()),
                "robot": sum(s.collisions_robot for s in w.stats.values()) // 2,
            },
            "errors_sent": self.errors_sent,
            "warnings_sent": self.warnings_sent,
            "startup_s": self.first_tick_at,
            "first_tick_epoch": self.first_tick_epoch,
            "wall_s": time.monotonic() - self.started,
            "timing": self.timing.summary(),
        }
        if self.options.trajectories:
            stacked = np.stack(self.trails)
            report["trajectories"] = {rid: stacked[:, i].tolist() for i, rid in enumerate(w.robot_ids)}
        return report

    def _write_report(self, outcome: str) -> None:
        report = self.report(outcome)
        summary = ", ".join(
            f"{r['id']}: {r['status']}" + (f" at tick {r['catch_tick']}" if r["caught"] else "")
            for r in report["robots"]
        )
        self._log(f"run ended: {outcome} after {report['ticks']} ticks ({summary}); collisions {report['collisions']}")
        if self.options.report:
            path = Path(self.options.report)
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(path.suffix + ".tmp")
                tmp.write_text(json.dumps(report, indent=1) + "\n", encoding="utf-8")
                tmp.replace(path)
            except OSError as exc:
                self._log(f"cannot write report {path}: {exc.strerror or exc}")

    @staticmethod
    def _log(text: str) -> None:
        print(f"[world] {text}", file=sys.stderr, flush=True)


def serve_world(scenario: Scenario, seed: int, options: WorldOptions) -> int:
    server = WorldServer(scenario, seed, options)

    with stop_signals(lambda signum: server.request_stop("interrupted")):
        return server.serve()
