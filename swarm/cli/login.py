"""``--credentials`` / ``--insecure``: a process's login to its run; ``--tls``: the run's certificates with it."""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import TYPE_CHECKING

from swarm.cli.common import UsageError

if TYPE_CHECKING:
    from swarm.core.scenario import Scenario

__all__ = ["client_connection", "client_tls", "login", "server_tls", "tls_endpoints", "uses_tls", "world_login"]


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


def uses_tls(args: argparse.Namespace, *endpoints: str | None) -> bool:
    """``--tls``, or an endpoint given as ``tls/HOST:PORT``."""
    if getattr(args, "tls_names", None) and not args.tls:
        raise UsageError("--tls-names names the hosts of a TLS certificate: add --tls")
    return args.tls or any(e is not None and e.startswith("tls/") for e in endpoints)


def tls_endpoints(args: argparse.Namespace, endpoints: list[str]) -> list[str]:
    """With ``--tls`` every ``tcp/`` endpoint as ``tls/``; without it, as given (the ``tls/`` ones chose TLS)."""
    from swarm.process.tls import TlsError, tls_endpoint

    if not args.tls:
        return list(endpoints)
    try:
        return [tls_endpoint(e) for e in endpoints]
    except TlsError as exc:
        raise UsageError(f"--tls: {exc}") from None


def _needs_login(credentials) -> None:
    if credentials is None:
        raise UsageError(
            "TLS (--tls or a tls/ endpoint) needs the run's credentials, not --insecure: over TLS the certificate "
            "proves the server, the run's login each client"
        )


def server_tls(args: argparse.Namespace, credentials, role: str, listen: list[str]):
    """``credentials`` with the TLS files of a process that listens (the world, a router): its certificate, for
    ``--tls-names`` or the ``listen`` hosts, issued in the credentials directory if missing (the run's CA too)."""
    from swarm.log import say
    from swarm.process.tls import TlsError, endpoint_names, ensure_server_certificate, host_names

    _needs_login(credentials)
    try:
        names = host_names(args.tls_names) if args.tls_names else endpoint_names(listen)
        files = ensure_server_certificate(args.credentials, args.run_id, role, names)
    except TlsError as exc:
        raise UsageError(f"--tls: {exc}") from None
    say(f"[{role}] TLS: {files.certificate} for {', '.join(names)}; clients check it with {files.ca}")
    return dataclasses.replace(credentials, tls=files)


def client_tls(args: argparse.Namespace, credentials, *, wait: float = 0.0):
    """``credentials`` with the run's CA certificate (``tls/ca.pem`` beside the credentials file), waited for up to
    ``wait`` seconds (the world beside us may be making it)."""
    from swarm.process.tls import TlsError, ca_certificate, client_files

    _needs_login(credentials)
    deadline = time.monotonic() + wait
    while not ca_certificate(args.credentials).exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    try:
        return dataclasses.replace(credentials, tls=client_files(args.credentials))
    except TlsError as exc:
        raise UsageError(f"--tls: {exc}") from None


def client_connection(args: argparse.Namespace, credentials, *, wait: float):
    """A client's (an agent's, a recorder's) endpoint and credentials: as given, or with TLS (``--tls``, or a
    ``tls/`` endpoint) the ``tls/`` endpoint and the credentials with the run's CA, waited for up to ``wait``
    seconds (swarm run's world may be making it)."""
    if not uses_tls(args, args.connect):
        return args.connect, credentials
    [connect] = tls_endpoints(args, [args.connect])
    return connect, client_tls(args, credentials, wait=wait)
