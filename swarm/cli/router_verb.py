"""``swarm router``: a Zenoh router opened from Python (no zenohd needed)."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarm import defaults
from swarm.cli.common import UsageError, endpoint, run_id
from swarm.cli.flags import add_tls_flags
from swarm.cli.login import server_tls, tls_endpoints, uses_tls

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    router = verbs.add_parser(
        "router",
        help="a Zenoh router (no zenohd needed)",
        description="A Zenoh router opened from Python: agents and recorders on other machines connect to it, and "
        "so does the world (swarm world --router). With a run's credentials it admits only that run's users and "
        "applies the run's access rules to each.",
    )
    router.add_argument(
        "--listen",
        type=endpoint,
        action="append",
        default=[],
        help="endpoint to listen on (default tcp/127.0.0.1:7447); repeatable",
    )
    router.add_argument(
        "--zenoh-config", metavar="FILE", default=None, help="a Zenoh JSON5 config (TLS, access control) to start from"
    )
    router.add_argument("--run-id", type=run_id, default=defaults.RUN_ID, help="the run --credentials are for")
    router.add_argument(
        "--credentials",
        metavar="DIR",
        default=None,
        help="the run's credentials directory: only its users get in, each with its role's rights",
    )
    router.add_argument("--insecure", action="store_true", help="admit anyone who reaches it")
    add_tls_flags(router, listens=True)
    router.set_defaults(func=router_verb)


def router_verb(args: argparse.Namespace) -> int:
    from swarm.process.credentials import CredentialsError, load_credentials
    from swarm.protocol.access import WORLD
    from swarm.world.router import serve_router

    if args.zenoh_config and not Path(args.zenoh_config).is_file():
        raise UsageError(f"--zenoh-config {args.zenoh_config}: no such file")
    if args.insecure == bool(args.credentials):
        raise UsageError("give --credentials DIR (the run's, as swarm world makes them) or --insecure")
    credentials = None
    if args.credentials:
        try:
            credentials = load_credentials(args.credentials, run_id=args.run_id, user=WORLD)
        except CredentialsError as exc:
            raise UsageError(str(exc)) from None
    listen = args.listen or ["tcp/127.0.0.1:7447"]
    if uses_tls(args, *listen):
        listen = tls_endpoints(args, listen)
        credentials = server_tls(args, credentials, "router", listen)
    try:
        return serve_router(listen, args.zenoh_config, credentials)
    except ConnectionError as exc:
        raise UsageError(f"cannot listen on {', '.join(listen)}: {exc}") from None
