"""``swarm teleop``: one robot driven from the keyboard of this terminal (docs/teleop.md). An agent like any other
(:class:`swarm.Agent`: the join, the token, rejoining are the library's), whose plan is what the keys hold.

The shell only: the terminal in cbreak mode (keys arrive one by one, not echoed; Ctrl-C still interrupts) read by a
thread, restored however the agent ends; a status line; pacing. What a key does is swarm/cli/teleop_keys.py.
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import termios
import threading
import time
import tty

from swarm.cli.common import UsageError
from swarm.cli.custom_agent import Agent
from swarm.cli.teleop_keys import DriveCommand, Limits, after_key, describe, limits_of, plan_of, split_keys
from swarm.contracts import Observation, Plan
from swarm.defaults import Exit

__all__ = ["Teleop", "register"]

STATUS_EVERY = 0.1  # seconds between two frames of the status line
HELP = "arrows drive · space stops · q quits"


class Teleop(Agent):
    """The keyboard's agent: ``plan`` answers each tick with the command the keys hold."""

    name = "swarm-teleop"
    description = (
        "Join a run as one robot's agent and drive it from this terminal's keyboard: the arrow keys change the "
        "velocity command within the robot's kinematics, space stops, q quits (docs/teleop.md)."
    )

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument(
            "--pace",
            type=_seconds,
            default=None,
            metavar="SECONDS",
            help="lockstep: hold each tick at least this long, so that a human can steer (default: the run's dt, "
            "real time; 0: as fast as the world goes; realtime runs are paced by the world)",
        )

    def start(self) -> int | None:
        if not os.isatty(sys.stdin.fileno()):
            raise UsageError("standard input is not a terminal: swarm teleop reads the arrow keys from one")
        self.fd = sys.stdin.fileno()
        self.command = DriveCommand()
        self.limits: Limits | None = None  # the robot's, once the world has granted it (setup)
        self.lock = threading.Lock()
        self.quit_by_key = False
        self.stopped = threading.Event()
        self.shown_at: float | None = None
        self.last_plan_at: float | None = None
        self.saved = termios.tcgetattr(self.fd)  # restored in close, however the agent ends
        tty.setcbreak(self.fd, termios.TCSANOW)
        self.reader = threading.Thread(target=self._read_keys, name="swarm-teleop-keys", daemon=True)
        self.reader.start()
        self.log(f"driving {self.args.robot} from the keyboard: {HELP}")
        return None

    def setup(self) -> None:
        robot = self.join.robot
        limits = limits_of(robot.kinematics, robot.moving_step, self.join.dt)
        with self.lock:
            self.limits = limits
        pace = self.args.pace
        self.pace = (self.join.dt if pace is None else pace) if str(self.join.mode) == "lockstep" else 0.0
        # a tick held longer than the world waits for it would be a tick missed: stay well within its timeout
        self.pace = min(self.pace, 0.8 * self.join.step_timeout)

    def plan(self, observation: Observation) -> Plan:
        if self.last_plan_at is not None:
            time.sleep(max(0.0, self.last_plan_at + self.pace - time.monotonic()))
        self.last_plan_at = time.monotonic()
        with self.lock:
            command, limits = self.command, self.limits
            self._show(observation, command, limits)
        return plan_of(command, limits, observation.position)

    def close(self) -> None:
        stopped = getattr(self, "stopped", None)
        if stopped is None:
            return  # start never got as far as the terminal
        stopped.set()
        termios.tcsetattr(self.fd, termios.TCSADRAIN, self.saved)
        if self.shown_at is not None and not self.quit_by_key:  # the last frame stays, on a line of its own
            sys.stdout.write("\n")
            sys.stdout.flush()
        self.reader.join(timeout=1.0)

    def run(self, args: argparse.Namespace, *, prog: str | None = None) -> int:
        code = super().run(args, prog=prog)
        # q is how one is meant to leave: a success, not an interruption
        return Exit.OK if getattr(self, "quit_by_key", False) and code == Exit.INTERRUPTED else code

    def _read_keys(self) -> None:
        pending = b""
        while not self.stopped.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.1)
            if not ready:
                continue
            try:
                data = os.read(self.fd, 64)
            except OSError:
                return
            if not data:
                return  # the terminal is gone
            keys, pending = split_keys(pending + data)
            for key in keys:
                if key == "quit":
                    with self.lock:
                        self.quit_by_key = True  # no frame after this one: the agent's last lines go below it
                        if self.shown_at is not None:
                            sys.stdout.write("\n")
                            sys.stdout.flush()
                    os.kill(os.getpid(), signal.SIGINT)  # the agent's own way out: it leaves the run cleanly
                    return
                with self.lock:
                    if self.limits is not None:  # before the join, no limits yet: nothing to change
                        self.command = after_key(self.command, key, self.limits)

    def _show(self, observation: Observation, command: DriveCommand, limits: Limits) -> None:
        now = time.monotonic()
        if self.quit_by_key or not sys.stdout.isatty():
            return
        if self.shown_at is not None and now - self.shown_at < STATUS_EVERY:
            return
        self.shown_at = now
        x, y = observation.position
        heading = f", heading {observation.heading * 57.29577951308232:.0f}°" if not limits.holonomic else ""
        line = (
            f"{observation.robot_id} · {describe(command, limits)} · at ({x:.2f}, {y:.2f}){heading} · "
            f"tick {observation.tick} · {HELP}"
        )
        sys.stdout.write(f"\r\033[K{line}")
        sys.stdout.flush()


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def register(verbs: argparse._SubParsersAction) -> None:
    teleop = Teleop()
    parser = verbs.add_parser("teleop", help="drive one robot from the keyboard", description=teleop.description)
    teleop.add_flags(parser)
    parser.set_defaults(func=lambda args: Teleop().run(args, prog="swarm teleop"))
