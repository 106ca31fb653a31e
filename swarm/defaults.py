"""Every default and exit code of the product, in one place (the CLI's help, the docs and the processes read
them from here)."""

from __future__ import annotations

from enum import IntEnum

__all__ = ["Exit", "exit_code_of"]

ENDPOINT = "tcp/127.0.0.1:7447"  # Zenoh's usual port, on loopback
RUN_ID = "default"

# timing of a run (seconds)
STEP_TIMEOUT = 2.0  # lockstep: how long a tick waits for the commands of every driven robot
TICK_PERIOD = 0.1  # realtime: how long a tick lasts
JOIN_TIMEOUT = 30.0  # how long the world waits for agents to join, and an agent or recorder for the world
STATUS_EVERY = 0.5  # while waiting for joins, the world says so this often
PROGRESS_EVERY = 5.0  # a long run prints a progress line this often
# an agent (or a recorder) gives a world whose liveliness token vanished this long to come back, then rejoins: a
# link cut for seconds (a robot on Wi-Fi, a partition between hosts) is ridden through (docs/deploy.md)
WORLD_GRACE = 10.0
# ... and swarm run's own agents and recorder, on the world's machine and loopback: a world gone is a world dead
LOCAL_WORLD_GRACE = 1.0
PENDING_JOIN_GRACE = 5.0  # a granted join whose agent has not declared its liveliness token is held this long

# what the world takes from the network (a flood of bad input must not stall a run)
INPUTS_PER_SECOND = 2000  # per robot (and for all keys that name no robot together); more are dropped unread
ANSWERS_PER_SECOND = 20  # rejections answered on errors/<robot> per robot and second; more are counted
LEASE_MS = 1000  # Zenoh link lease: a hung process is noticed after about this long
TX_QUEUE_BATCHES = 16  # the world's send queue per link, in batches of 64 KiB (Zenoh's default: 2, its most: 16)

# recording
MAP_EVERY = 20  # ticks between two imaginary maps of a robot in its debug data
MAP_HALF_WIDTH = 6.0  # metres around the robot that its debug map covers
MAPS_RECORDED = 8  # robots whose imaginary maps a recording holds without --maps (the first ones; one 3-D view each)
MAP_CELLS = 25  # grid cells per side of a debug map
FLUSH_EVERY = 1.0  # seconds between flushes of the recording file (a killed recorder loses at most this)
LIVE_FLUSH_EVERY = 0.2  # the same with a live viewer attached
BATCH_EVERY = 0.1  # seconds between two looks of the recorder at what arrived
VIEWER_PORT = 9876  # rerun's default: a viewer the user already has open there is reused


class Exit(IntEnum):
    """Exit codes of every swarm process."""

    OK = 0  # done: the run ended with caught, timeout or incomplete (the world), or the process did its job
    FAILED = 1  # the run ended without a result (no_agents, error) or a child process failed
    USAGE = 2  # bad command line or input file: one line on stderr says what
    UNREACHABLE = 3  # the world could not be reached, or disappeared
    REFUSED = 4  # the world refused this agent (unknown robot, driven by another agent, run over)
    INTERRUPTED = 130  # SIGINT or SIGTERM (128 + SIGINT, as shells report Ctrl-C)


def exit_code_of(outcome: str) -> Exit:
    """The world process's exit code for a run's outcome."""
    return Exit.OK if outcome in ("caught", "timeout", "incomplete") else Exit.FAILED
