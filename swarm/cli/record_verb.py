"""``swarm record``: subscribe to a run and write it to one Rerun .rrd."""

from __future__ import annotations

import argparse

from swarm import defaults
from swarm.cli.common import check_writable, endpoint, positive_float, robot_choice, run_id
from swarm.cli.flags import add_login_flags, add_tls_flags, add_world_grace_flag
from swarm.cli.login import client_connection, login

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    record = verbs.add_parser(
        "record",
        help="record a run (any agents) to a Rerun .rrd",
        description="Subscribe to a run and write its ground truth and the robots' planning "
        "data (debug messages) to one .rrd file.",
    )
    record.add_argument("--connect", type=endpoint, default=defaults.ENDPOINT)
    record.add_argument("--run-id", type=run_id, default=defaults.RUN_ID)
    record.add_argument("--out", metavar="PATH", required=True, help="the .rrd file to write")
    record.add_argument("--join-timeout", type=positive_float, default=defaults.JOIN_TIMEOUT)
    add_world_grace_flag(record)
    record.add_argument("--viewer", action="store_true", help="also stream live to a spawned viewer")
    record.add_argument(
        "--maps",
        metavar="IDS",
        type=robot_choice,
        default=None,
        help="whose imaginary maps to record and show, robot ids separated by commas or 'all' "
        f"(default: the first {defaults.MAPS_RECORDED})",
    )
    record.add_argument("--zenoh-config", metavar="FILE", default=None)
    add_login_flags(record, "the recorder's credentials file (recorder.json of the run's credentials)")
    add_tls_flags(record, listens=False)
    # The recording and the Zenoh session are closed once the verb returns: the process then skips the interpreter's
    # teardown of numpy, pyarrow and rerun, which a `swarm run --record` would otherwise wait for at its end.
    record.set_defaults(func=record_verb, exit_at_once=True)


def record_verb(args: argparse.Namespace) -> int:
    from swarm.process.preload import preload

    preload(
        "swarm.recording.run_recording", "warm_up"
    )  # rerun loads while the recorder connects and waits for the world
    from swarm.world.recorder import RecorderOptions, run_recorder

    check_writable(args.out, "recording")
    connect, credentials = client_connection(args, login(args, "recorder"), wait=args.join_timeout)
    return run_recorder(
        RecorderOptions(
            connect=connect,
            run_id=args.run_id,
            out=args.out,
            join_timeout=args.join_timeout,
            world_grace=args.world_grace,
            viewer=args.viewer,
            zenoh_config=args.zenoh_config,
            maps=args.maps,
            credentials=credentials,
        )
    )
