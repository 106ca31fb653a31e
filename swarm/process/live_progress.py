"""``swarm run``'s one updating line on a terminal: tick/max, robots caught, obstacle and robot–robot collisions,
ticks per second.

The line is made from the run's own ``state`` and ``status`` messages, read by a spectator session (the run's
``viewer`` login): the world's progress lines come every 5 s only, which is too seldom for a line that updates a
few times a second, and parsing them would tie the launcher to their wording. :class:`Tally` folds the messages
(pure, tested alone); :class:`LiveLine` is the shell that opens the session and redraws the line. Zenoh is imported
only once the run's processes are started (no fork happens after that), in :meth:`LiveLine.open`.
"""

from __future__ import annotations

import re
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TextIO

from swarm.core.kinds import EventKind, RobotStatus
from swarm.protocol import State, Status
from swarm.protocol.codec import decode

__all__ = ["REDRAW_EVERY", "LiveLine", "Tally", "progress_line"]

REDRAW_EVERY = 0.25  # seconds between two frames of the line: a few a second, readable, cheap
RATE_WINDOW = 2.0  # ticks/s is measured over windows of this many seconds (the last one's rate kept until the next)
RATE_MIN_SPAN = 0.2  # ... at least this long: a rate over a shorter span jumps about
CLEAR = "\r\033[K"  # back to the line's start, erase it
WORLD_PROGRESS = re.compile(r"\[world\] tick \d+/\d+: ")


@dataclass(frozen=True)
class Tally:
    """What the line shows, folded from the run's messages. Collisions are counted from the ``collision`` events
    as the world's report counts them: one per robot and obstacle, one per pair of robots."""

    tick: int = 0
    max_ticks: int = 0
    robots: int = 0
    caught: int = 0
    obstacle_collisions: int = 0
    robot_collisions: int = 0
    phase: str = "waiting"
    rate_mark: tuple[float, int] | None = None  # (when, tick) at the start of the rate window
    ticks_per_s: float | None = None

    def with_state(self, state: State, now: float) -> Tally:
        collisions = [e for e in state.events if e.kind == EventKind.COLLISION]
        between_robots = sum(1 for e in collisions if e.other.startswith("robot:"))
        mark, rate = self.rate_mark, self.ticks_per_s
        if mark is None or state.tick < mark[1]:
            mark = (now, state.tick)
        elif now - mark[0] >= RATE_MIN_SPAN:
            rate = (state.tick - mark[1]) / (now - mark[0])
            if now - mark[0] >= RATE_WINDOW:
                mark = (now, state.tick)
        return replace(
            self,
            phase="running" if self.phase == "waiting" else self.phase,  # its status may have come before we looked
            tick=state.tick,
            robots=len(state.robots),
            caught=sum(1 for r in state.robots if r.status == RobotStatus.CAUGHT),
            obstacle_collisions=self.obstacle_collisions + len(collisions) - between_robots,
            robot_collisions=self.robot_collisions + between_robots,
            rate_mark=mark,
            ticks_per_s=rate,
        )

    def with_status(self, status: Status) -> Tally:
        return replace(
            self,
            phase=str(status.phase),
            max_ticks=status.max_ticks,
            robots=self.robots or len(status.robots),
            tick=max(self.tick, status.tick),
        )


def progress_line(tally: Tally) -> str:
    """``tick 40/100 · caught 1/3 · collisions: 0 obstacle, 1 robot–robot · 38.5 ticks/s``"""
    if tally.phase == "waiting" and tally.tick == 0:
        return f"waiting for {tally.robots} robot(s) to join" if tally.robots else "waiting for the world"
    rate = "-" if tally.ticks_per_s is None else f"{tally.ticks_per_s:.1f}"
    return (
        f"tick {tally.tick}/{tally.max_ticks or '?'} · caught {tally.caught}/{tally.robots} · collisions: "
        f"{tally.obstacle_collisions} obstacle, {tally.robot_collisions} robot–robot · {rate} ticks/s"
    )


class LiveLine:
    """The line on ``stream`` (a terminal), fed by a spectator session of the run. :meth:`redraw` (from the
    launcher's loop) draws a new frame at most every :data:`REDRAW_EVERY` s; :meth:`close` leaves the last frame on
    its own line. Best effort: a session that cannot open leaves the terminal with no line, the run goes on."""

    def __init__(self, stream: TextIO, tally: Tally, clock: Callable[[], float] = time.monotonic):
        self.stream, self.clock = stream, clock
        self.tally = tally
        self._lock = threading.Lock()
        self._transport = None
        self._drawn_at: float | None = None
        self._shown = ""
        self._closed = False
        self._copying: threading.Thread | None = None

    def open(self, connect: str, run_id: str, credentials_file: Path | None) -> LiveLine:
        from swarm.process.credentials import load_credentials
        from swarm.process.tls import client_files
        from swarm.process.zenoh_transport import ZenohTransport, agent_config
        from swarm.protocol.access import VIEWER
        from swarm.protocol.keys import Keys

        try:
            login = None if credentials_file is None else load_credentials(credentials_file, run_id=run_id, user=VIEWER)
            if login is not None and connect.startswith("tls/"):  # a run with --tls: the run's CA checks the world
                login = replace(login, tls=client_files(credentials_file))
            self._transport = ZenohTransport.open(lambda: agent_config(connect, None, login), retry_for=2.0)
        except (ConnectionError, OSError, ValueError):
            return self
        keys = Keys(run_id)
        self._transport.subscribe(keys.state, lambda sample: self._fold(State, sample.payload))
        self._transport.subscribe(keys.status, lambda sample: self._fold(Status, sample.payload))
        return self

    def _fold(self, kind: type, payload: object) -> None:
        if not isinstance(payload, bytes):
            return  # over the size limit: a state this large is not ours to show
        try:
            message = decode(payload, kind)
        except ValueError:
            return
        now = self.clock()
        with self._lock:
            self.tally = self.tally.with_state(message, now) if kind is State else self.tally.with_status(message)

    def redraw(self) -> None:
        now = self.clock()
        if self._closed or (self._drawn_at is not None and now - self._drawn_at < REDRAW_EVERY):
            return
        self._drawn_at = now
        with self._lock:
            self._shown = progress_line(self.tally)
            self.stream.write(CLEAR + self._shown)
            self.stream.flush()

    def print_above(self, text: str, log: TextIO) -> None:
        """A log line (to ``log``, the same terminal) above the progress line, which is then drawn again: a child's
        line written straight to the terminal would run on from the end of the frame."""
        with self._lock:
            self.stream.write(CLEAR)
            self.stream.flush()
            log.write(text.rstrip("\n") + "\n")
            log.flush()
            self.stream.write(self._shown)
            self.stream.flush()

    def pass_through(self, pipe, log: TextIO) -> threading.Thread:
        """Copy a child's lines from ``pipe`` to ``log`` above the line, until the pipe closes; the world's own
        progress lines (every 5 s) are left out: this line says it all, and more often."""

        def copy() -> None:
            with pipe:
                for raw in pipe:
                    text = raw.decode("utf-8", "replace")
                    if not WORLD_PROGRESS.match(text):
                        self.print_above(text, log)

        self._copying = threading.Thread(target=copy, name="swarm-run-log", daemon=True)
        self._copying.start()
        return self._copying

    def drain(self, timeout: float) -> None:
        """Wait (at most ``timeout`` s) for the passed-through lines of a child that has exited, so that they come
        before what is printed next."""
        if self._copying is not None:
            self._copying.join(timeout)

    def close(self) -> None:
        """Stop the session; the last frame stays, on a line of its own (once: later calls do nothing)."""
        if self._closed:
            return
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        self._drawn_at = None
        self.redraw()
        with self._lock:
            self._closed = True
            self._shown = ""  # lines passed through from now on are plain lines
            self.stream.write("\n")
            self.stream.flush()
