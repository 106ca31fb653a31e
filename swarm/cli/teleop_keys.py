"""``swarm teleop``'s functional core: the bytes a terminal sends for a key, the key's effect on the velocity
command, and the command as a robot's plan. No terminal, no clock, no network here (swarm/cli/teleop_verb.py is the
shell around it).

A holonomic robot is driven in world axes: ↑ ↓ change vy, → ← change vx, and its plan is a waypoint one tick of that
velocity away (a holonomic robot takes waypoints; a velocity would move it along its heading instead). A unicycle or
an Ackermann car is driven as one drives it: ↑ ↓ change the forward speed v, ← → the turn rate ω (counter-clockwise
positive), sent as a ``velocity`` command. Each press moves a component by a fifth of its limit, never beyond it;
space stops (both components 0); q quits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from swarm.contracts import Plan
from swarm.core.kinematics import DEFAULT_MAX_STEERING

__all__ = ["STEPS", "DriveCommand", "Limits", "after_key", "describe", "limits_of", "plan_of", "split_keys"]

STEPS = 5  # presses from standstill to a component's limit

# what a terminal sends for each key; arrows come as CSI (ESC [ A) or, in application-cursor mode, SS3 (ESC O A)
KEYS = {
    b"\x1b[A": "up",
    b"\x1b[B": "down",
    b"\x1b[C": "right",
    b"\x1b[D": "left",
    b"\x1bOA": "up",
    b"\x1bOB": "down",
    b"\x1bOC": "right",
    b"\x1bOD": "left",
    b" ": "stop",
    b"q": "quit",
    b"Q": "quit",
}
_PREFIXES = {sequence[:n] for sequence in KEYS for n in range(1, len(sequence))}


def split_keys(data: bytes) -> tuple[list[str], bytes]:
    """The keys in ``data`` and what is left over: the start of a sequence cut off at the end of a read, kept to be
    completed by the next one. Bytes that are no key (another letter, an unknown escape) are skipped."""
    keys: list[str] = []
    i = 0
    while i < len(data):
        for length in (3, 1):
            key = KEYS.get(data[i : i + length])
            if key is not None:
                keys.append(key)
                i += length
                break
        else:
            if data[i:] in _PREFIXES:
                return keys, data[i:]
            i += 1
    return keys, b""


@dataclass(frozen=True)
class Limits:
    """How far the keys may take a robot: ``holonomic`` (components vx, vy, each within ``max_speed``, and so is
    their norm) or steering (v within ``max_speed``, ω within ``max_turn``); ``dt``, the seconds of a tick."""

    holonomic: bool
    max_speed: float
    max_turn: float
    dt: float


def limits_of(kinematics, moving_step: float, dt: float) -> Limits:
    """From the join reply's ``robot.kinematics`` (absent: a holonomic robot of the protocol's first version, whose
    top speed is its moving step per tick)."""
    kind = getattr(kinematics, "kind", "holonomic")
    max_speed = getattr(kinematics, "max_speed", None) or moving_step / dt
    if kind == "holonomic":
        return Limits(True, max_speed, 0.0, dt)
    if kind == "unicycle":
        return Limits(False, max_speed, kinematics.max_angular_speed or math.pi / dt, dt)
    # a car turns at most as its tightest circle at its top speed allows: ω = v·tan(steering)/L
    steering = kinematics.max_steering or DEFAULT_MAX_STEERING
    return Limits(False, max_speed, max_speed * math.tan(steering) / kinematics.wheelbase, dt)


@dataclass(frozen=True)
class DriveCommand:
    """The command the keys hold: (vx, vy) m/s for a holonomic robot, (v m/s, ω rad/s) for a steering one."""

    first: float = 0.0
    second: float = 0.0
    quit: bool = False


def after_key(command: DriveCommand, key: str, limits: Limits) -> DriveCommand:
    """The command after one key."""
    if key == "quit":
        return replace(command, quit=True)
    if key == "stop":
        return replace(command, first=0.0, second=0.0)
    speed, turn = limits.max_speed / STEPS, limits.max_turn / STEPS
    if limits.holonomic:  # world axes: right/left is x, up/down is y
        change = {"up": (0.0, speed), "down": (0.0, -speed), "right": (speed, 0.0), "left": (-speed, 0.0)}
        bounds = (limits.max_speed, limits.max_speed)
    else:  # up/down is speed, left turns counter-clockwise
        change = {"up": (speed, 0.0), "down": (-speed, 0.0), "left": (0.0, turn), "right": (0.0, -turn)}
        bounds = (limits.max_speed, limits.max_turn)
    if key not in change:
        return command
    first, second = (_clip(value + delta, bound) for value, delta, bound in zip(_pair(command), change[key], bounds))
    return replace(command, first=first, second=second)


def plan_of(command: DriveCommand, limits: Limits, position: np.ndarray) -> Plan:
    """This tick's plan: a waypoint one tick of (vx, vy) away, the norm within the top speed (the world clips a
    farther one, with a warning); or the velocity (v, ω), staying put as its waypoint."""
    here = np.asarray(position, dtype=float)
    if not limits.holonomic:
        return Plan(waypoint=here.copy(), velocity=(command.first, command.second))
    velocity = np.array(_pair(command))
    speed = float(np.hypot(*velocity))
    if speed > limits.max_speed:
        velocity *= limits.max_speed / speed
    return Plan(waypoint=here + velocity * limits.dt)


def describe(command: DriveCommand, limits: Limits) -> str:
    """The command as the status line shows it."""
    if limits.holonomic:
        return f"vx {command.first:+.2f} vy {command.second:+.2f} m/s"
    return f"v {command.first:+.2f} m/s ω {command.second:+.2f} rad/s"


def _pair(command: DriveCommand) -> tuple[float, float]:
    return command.first, command.second


def _clip(value: float, bound: float) -> float:
    # a sum of fifths is not exactly the limit or zero: snap within a rounding of either
    if abs(value) < bound * 1e-9:
        return 0.0
    return max(-bound, min(bound, value))
