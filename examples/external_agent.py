#!/usr/bin/env python3
"""An outside robot agent for swarm, written against docs/protocol.md only.

It imports nothing from the swarm project: just the Zenoh binding (`pip install eclipse-zenoh`) and the
standard library. Its planner is deliberately simple — greedy with a safety margin: head straight for the
target by one moving step; if that point comes within `--margin` of anything it senses, try directions turned
by ±15°, ±30°, … and take the first safe one; if none is safe, stay put.

How it drives the robot to that waypoint (`--drive`, default `auto`):

* `waypoint`: it sends the waypoint (`cmd.waypoint`); the world moves the robot there (a steering robot through
  the world's own controller).
* `velocity`: it sends a velocity (`cmd.velocity`, {"v": m/s, "omega": rad/s}), computed here from the sensed
  `position` and `heading` and the waypoint: turn toward it, ω = clamp(bearing error / dt, ±max_angular_speed),
  and go at v = clamp(distance / dt, 0, max_speed) · max(0, cos(bearing error)) (in place while the waypoint is
  more than 90° off), within the limits of `join_ok.robot.kinematics` (acceleration limits counted from its own
  previous command). If the arc that (v, ω) drives in one tick would end within `--margin` of a sensed body
  (and closer than the robot is now), it turns in place instead: a round robot turning touches nothing new.
* `auto`: `velocity` when `join_ok.robot.kinematics.kind` is `"unicycle"`, else `waypoint` — holonomic robots,
  worlds that send no kinematics, and Ackermann cars, which cannot turn in place: for them the world's own
  controller (pure pursuit within their steering limits) follows the waypoints. `--drive velocity` on a car
  falls back to waypoints, saying so; on a holonomic robot it drives by velocity like a unicycle without a turn
  limit.

It logs on stderr how it drives (`driving r0 (unicycle) by velocity commands`) and, at the end, how many
commands of each kind it sent.

    python examples/external_agent.py --connect tcp/127.0.0.1:7447 --run-id demo --robot r0 \
        --credentials robot-r0.json

The credentials file is the robot's own, from the run's credentials (`swarm run --external r0` says where it
is; `swarm world --credentials DIR` writes one per robot): a JSON object with the Zenoh `user` and `password` to
log in with (docs/protocol.md, Security). Leave it out only for a world started with `--insecure`.
"""

from __future__ import annotations

import argparse
import base64
import itertools
import json
import math
import os
import queue
import sys
import time
from array import array

import zenoh

PROTOCOL_VERSION = 1


def log(robot: str, text: str) -> None:
    print(f"[external {robot}] {text}", file=sys.stderr, flush=True)


def zenoh_config(connect: str, login: dict | None) -> zenoh.Config:
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("connect/endpoints", json.dumps([connect]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("transport/link/tx/lease", "1000")
    if login is not None:  # the world checks our user and password before anything else
        config.insert_json5("transport/auth/usrpwd", json.dumps({"user": login["user"], "password": login["password"]}))
    return config


def open_with_retry(connect: str, login: dict | None, patience: float) -> zenoh.Session:
    """A client fails at once if the world is not listening yet (or refuses our login): keep trying for
    `patience` seconds."""
    deadline = time.monotonic() + patience
    while True:
        try:
            return zenoh.open(zenoh_config(connect, login))
        except zenoh.ZError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


# the same in every join this process sends: a retry after a late reply gets the grant that reply carried, and a
# join after the world was out of sight (a cut link) gets our robot back
NONCE = os.urandom(8).hex()


def join(session: zenoh.Session, prefix: str, robot: str, patience: float) -> dict:
    request = json.dumps(
        {
            "v": PROTOCOL_VERSION,
            "type": "join",
            "robot": robot,
            "pid": os.getpid(),
            "agent": "examples/external_agent.py",
            "nonce": NONCE,
        }
    )
    deadline = time.monotonic() + patience
    while time.monotonic() < deadline:
        for reply in session.get(f"{prefix}/join/{robot}", payload=request, timeout=1.0):
            if reply.ok is None:
                continue
            message = json.loads(reply.ok.payload.to_bytes())
            if message.get("type") == "join_ok":
                return message
            raise SystemExit(f"join refused: {message.get('reason')}")
        time.sleep(0.2)  # nobody answered yet: the world may still be starting
    raise SystemExit(f"no world answered within {patience:g} s")


def wrap(angle: float) -> float:
    """``angle`` in [-π, π]."""
    return math.remainder(angle, math.tau)


def clamp(value: float, low: float, high: float) -> float:
    return max(low, min(high, value))


def arc_end(x: float, y: float, heading: float, v: float, omega: float, t: float) -> tuple[float, float]:
    """Where a robot at (x, y) facing `heading` is after driving (v, ω) for t seconds: on an arc whose chord has
    the length v·t·sin(ω·t/2)/(ω·t/2), in the direction heading + ω·t/2."""
    half = 0.5 * omega * t
    chord = v * t * (math.sin(half) / half if abs(half) > 1e-9 else 1.0)
    return x + chord * math.cos(heading + half), y + chord * math.sin(heading + half)


class Drive:
    """Velocity commands within the limits in `join_ok.robot.kinematics` (a limit that is null or absent does
    not apply)."""

    def __init__(self, kinematics: dict, dt: float) -> None:
        self.dt = dt
        self.max_speed = float(kinematics["max_speed"])
        self.max_turn = kinematics.get("max_angular_speed")  # rad/s
        self.max_acceleration = kinematics.get("max_acceleration")  # m/s²
        self.max_turn_acceleration = kinematics.get("max_angular_acceleration")  # rad/s²
        self.v = self.omega = 0.0  # our previous command: the acceleration limits count from it

    def limit(self, v: float, omega: float) -> tuple[float, float]:
        v = clamp(v, -self.max_speed, self.max_speed)
        if self.max_acceleration is not None:
            change = self.max_acceleration * self.dt
            v = clamp(v, self.v - change, self.v + change)
        if self.max_turn is not None:
            omega = clamp(omega, -self.max_turn, self.max_turn)
        if self.max_turn_acceleration is not None:
            change = self.max_turn_acceleration * self.dt
            omega = clamp(omega, self.omega - change, self.omega + change)
        return v, omega

    def toward(self, sense: dict, waypoint: list[float], radius: float, margin: float) -> tuple[float, float]:
        """(v, ω) that drives the robot toward `waypoint` this tick, turning in place if that arc is not safe."""
        x, y = sense["position"]
        heading = sense["heading"]
        dx, dy = waypoint[0] - x, waypoint[1] - y
        distance = math.hypot(dx, dy)
        error = wrap(math.atan2(dy, dx) - heading) if distance > 1e-9 else 0.0
        speed = clamp(distance / self.dt, 0.0, self.max_speed) * max(0.0, math.cos(error))
        v, omega = self.limit(speed, error / self.dt)
        bodies = sensed_bodies(sense)
        landing = arc_end(x, y, heading, v, omega, self.dt)
        if v != 0.0 and clearance(landing, radius, bodies) < min(margin, clearance((x, y), radius, bodies)):
            v, omega = self.limit(0.0, omega)
        self.v, self.omega = v, omega
        return v, omega


def drive_mode(choice: str, kinematics: dict | None) -> tuple[str, str]:
    """(`velocity` or `waypoint`, why): the rule of `--drive` (see the top of this file)."""
    kind = (kinematics or {}).get("kind", "holonomic")
    if choice == "auto":
        return ("velocity" if kind == "unicycle" else "waypoint"), kind
    if choice == "velocity" and (kinematics is None or kind == "ackermann"):
        why = "no kinematics in join_ok" if kinematics is None else "a car cannot turn in place"
        return "waypoint", f"{kind}; --drive velocity refused: {why}"
    return choice, kind


def sensed_bodies(sense: dict) -> list[dict]:
    """Everything the robot senses as discs {position, radius}: the sensed obstacles and peers; a lidar robot's scan
    returns (radius 0: beam b points at heading + angle_min + b * angle_increment, ranges packed float32, +inf = no
    return); and the boxes, polygons, walls and map segments in `shapes`, as points every 0.1 m along their edges
    (radius: half the thickness)."""
    bodies = list(sense["obstacles"]) + list(sense["peers"])
    scan = sense.get("scan")
    if scan is not None:
        x, y = sense["position"]
        ranges = array("f", base64.b64decode(scan["ranges_f32"]))
        if sys.byteorder != "little":
            ranges.byteswap()
        for b, r in enumerate(ranges):
            if math.isfinite(r):
                angle = sense.get("heading", 0.0) + scan["angle_min"] + b * scan["angle_increment"]
                bodies.append({"position": [x + r * math.cos(angle), y + r * math.sin(angle)], "radius": 0.0})
    for shape in sense.get("shapes", []):
        points = shape["points"] + (shape["points"][:1] if shape["closed"] else [])
        for (ax, ay), (bx, by) in itertools.pairwise(points):
            pieces = max(1, math.ceil(math.dist((ax, ay), (bx, by)) / 0.1))
            for k in range(pieces + 1):
                t = k / pieces
                bodies.append({"position": [ax + t * (bx - ax), ay + t * (by - ay)], "radius": shape["thickness"] / 2})
    return bodies


def clearance(point: tuple[float, float], radius: float, bodies: list[dict]) -> float:
    """Smallest surface-to-surface gap between a robot at `point` and the sensed bodies."""
    gaps = [math.dist(point, b["position"]) - b["radius"] - radius for b in bodies]
    return min(gaps, default=math.inf)


def greedy_waypoint(sense: dict, radius: float, step: float, margin: float) -> tuple[list[float], list[list[float]]]:
    """The waypoint, and the candidates tried on the way (sent as the 'population' of the debug data)."""
    x, y = sense["position"]
    if sense["target"] is None:
        return [x, y], []
    tx, ty = sense["target"]
    distance = math.hypot(tx - x, ty - y)
    if distance < 1e-9:
        return [x, y], []
    reach = min(step, distance)
    heading = math.atan2(ty - y, tx - x)
    bodies = sensed_bodies(sense)
    tried = []
    for turn in [0] + [s * k for k in range(15, 181, 15) for s in (1, -1)]:
        angle = heading + math.radians(turn)
        candidate = [x + reach * math.cos(angle), y + reach * math.sin(angle)]
        tried.append(candidate)
        if clearance(candidate, radius, bodies) >= margin:
            return candidate, tried
    return [x, y], tried


def debug_message(sense: dict, robot: str, waypoint: list[float], tried: list[list[float]], plan_ms: float) -> bytes:
    """Planning data for recorders (docs/protocol.md, `debug`)."""
    return json.dumps(
        {
            "v": PROTOCOL_VERSION,
            "type": "debug",
            "tick": sense["tick"],
            "robot": robot,
            "position": sense["position"],
            "waypoint": waypoint,
            "population": tried,
            "plan_ms": plan_ms,
        }
    ).encode()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--connect", default="tcp/127.0.0.1:7447")
    parser.add_argument("--run-id", default="default")
    parser.add_argument("--robot", required=True)
    parser.add_argument("--margin", type=float, default=0.3, help="clearance to keep from every sensed body (m)")
    parser.add_argument("--join-timeout", type=float, default=30.0)
    parser.add_argument(
        "--world-grace", type=float, default=10.0, help="seconds to wait for a world out of sight, then join again"
    )
    parser.add_argument(
        "--credentials",
        metavar="FILE",
        default=None,
        help="this robot's credentials (JSON); waited for up to --join-timeout",
    )
    parser.add_argument(
        "--drive",
        choices=("auto", "waypoint", "velocity"),
        default="auto",
        help="send waypoints or velocities; auto: velocities for a unicycle robot, waypoints otherwise",
    )
    parser.add_argument(
        "--debug",
        choices=("attach", "key"),
        default=None,
        help="send planning data for recorders: attached to each cmd, or on swarm/<run>/debug/<robot>",
    )
    args = parser.parse_args()
    prefix = f"swarm/{args.run_id}"
    inbox: queue.SimpleQueue = queue.SimpleQueue()

    login = None
    if args.credentials:
        deadline = time.monotonic() + args.join_timeout  # `swarm run ... &` may not have written it yet
        while not os.path.exists(args.credentials) and time.monotonic() < deadline:
            time.sleep(0.05)
        try:
            with open(args.credentials, encoding="utf-8") as file:
                login = json.load(file)
            login = {"user": str(login["user"]), "password": str(login["password"])}
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log(args.robot, f"cannot read the credentials file {args.credentials}: {exc}")
            return 2
    try:
        session = open_with_retry(args.connect, login, args.join_timeout)
    except zenoh.ZError as exc:
        log(args.robot, f"cannot reach {args.connect} (or it refused our login): {exc}")
        return 3
    keep = []  # Zenoh undeclares a subscriber or token as soon as its Python object is garbage-collected
    try:
        keep.append(
            session.liveliness().declare_subscriber(
                f"{prefix}/world/alive", lambda s: inbox.put(("world", s.kind == zenoh.SampleKind.PUT)), history=True
            )
        )
        keep.append(
            session.declare_subscriber(f"{prefix}/status", lambda s: inbox.put(("status", s.payload.to_bytes())))
        )
        keep.append(
            session.declare_subscriber(
                f"{prefix}/errors/{args.robot}", lambda s: inbox.put(("error", s.payload.to_bytes()))
            )
        )
        welcome = join(session, prefix, args.robot, args.join_timeout)
        token, me = welcome["token"], welcome["robot"]
        keep.append(
            session.declare_subscriber(
                f"{prefix}/sense/{args.robot}", lambda s: inbox.put(("sense", s.payload.to_bytes()))
            )
        )
        keep.append(session.liveliness().declare_token(f"{prefix}/alive/{args.robot}"))
        commands = session.declare_publisher(f"{prefix}/cmd/{args.robot}")
        debug_key = f"{prefix}/debug/{args.robot}"
        log(args.robot, f"joined run {args.run_id} at tick {welcome['tick']}")
        mode, why = drive_mode(args.drive, me.get("kinematics"))
        drive = Drive(me["kinematics"], welcome["dt"]) if mode == "velocity" else None
        log(args.robot, f"driving {args.robot} ({why}) by {mode} commands")
        sent = {"velocity": 0, "waypoint": 0}
        world_gone_at = None
        while True:
            try:
                kind, value = inbox.get(timeout=0.25)
            except queue.Empty:
                kind, value = "idle", None
            if kind == "world" and value and world_gone_at is not None:  # back: the same join, a token for now
                world_gone_at = None
                token = join(session, prefix, args.robot, args.join_timeout)["token"]
                log(args.robot, "the world is back: joined again")
            elif kind == "world" and not value:
                world_gone_at = time.monotonic()
            elif kind == "status":
                status = json.loads(value)
                if status.get("phase") == "ended":
                    log(args.robot, f"run ended: {status.get('outcome')}")
                    log(args.robot, f"sent {sent['velocity']} velocity and {sent['waypoint']} waypoint commands")
                    return 0
            elif kind == "error":
                log(args.robot, f"the world rejected a command: {json.loads(value).get('reason')}")
            elif kind == "sense":
                sense = json.loads(value)
                started = time.perf_counter()
                waypoint, tried = greedy_waypoint(sense, me["radius"], me["moving_step"], args.margin)
                command = {"v": PROTOCOL_VERSION, "type": "cmd", "tick": sense["tick"], "token": token}
                if drive is not None and "heading" in sense:  # a world that sends no heading gets waypoints
                    v, omega = drive.toward(sense, waypoint, me["radius"], args.margin)
                    command["velocity"] = {"v": v, "omega": omega}
                    sent["velocity"] += 1
                else:
                    command["waypoint"] = waypoint
                    sent["waypoint"] += 1
                command = json.dumps(command)
                debug = (
                    None
                    if args.debug is None
                    else debug_message(sense, args.robot, waypoint, tried, (time.perf_counter() - started) * 1e3)
                )
                if args.debug == "attach":
                    commands.put(command, attachment=debug)
                else:
                    if args.debug == "key":  # before the cmd: see docs/protocol.md, `debug`, for why
                        session.put(debug_key, debug)
                    commands.put(command)
            if world_gone_at is not None and time.monotonic() - world_gone_at > args.world_grace:
                log(args.robot, "the world disappeared; exiting")
                return 3
    except SystemExit as refused:
        log(args.robot, str(refused))
        return 4
    finally:
        session.close()  # undeclares everything; never leave a session open at exit (it can hang)


if __name__ == "__main__":
    sys.exit(main())
