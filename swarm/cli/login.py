"""``--credentials`` / ``--insecure``: a process's login to its run."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING

from swarm.cli.common import UsageError

if TYPE_CHECKING:
    from swarm.core.scenario import Scenario

__all__ = ["login", "world_login"]


def login(args: argparse.Namespace, user: str, *, wait: float = 0.0):
    """The credentials of ``user`` for this run (``--credentials``), or None with ``--insecure``. ``wait``: seconds
    to wait for a credentials file that is not there yet (the run that makes it may be starting beside us)."""
    from swarm.process.credentials import CredentialsError, load_credentials, role_file

    if args.insecure and args.credentials:
        raise UsageError("--credentials and --insecure: give one")
    if args.insecure:
        return None
    if not args.credentials:
        raise UsageError(
            f"give --credentials FILE ({user}'s, from the run's credentials: see swarm world --credentials) "
            "or --insecure"
        )
    given = Path(args.credentials)
    deadline = time.monotonic() + wait
    while not (role_file(given, user) if given.is_dir() else given).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        return load_credentials(given, run_id=args.run_id, user=user)
    except CredentialsError as exc:
        raise UsageError(str(exc)) from None


def world_login(args: argparse.Namespace, scenario: Scenario):
    """The world's credentials for this run, every user's file made in the ``--credentials`` directory if missing
    (or None with ``--insecure``)."""
    from swarm.process.credentials import CredentialsError, ensure_credentials, load_credentials, run_users
    from swarm.protocol.access import WORLD

    if args.insecure and args.credentials:
        raise UsageError("--credentials and --insecure: give one")
    if args.insecure:
        return None
    if not args.credentials:
        raise UsageError("give --credentials DIR (each role's file is made there if missing) or --insecure")
    folder = Path(args.credentials)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--credentials {folder}: the world takes the run's credentials directory")
    try:
        ensure_credentials(folder, args.run_id, run_users([r.id for r in scenario.robots]))
        return load_credentials(folder, run_id=args.run_id, user=WORLD)
    except (CredentialsError, OSError) as exc:
        raise UsageError(f"--credentials {folder}: {exc}") from None
