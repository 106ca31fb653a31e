"""A run's credentials: one random password per role (the world, each robot's agent, a recorder, a viewer), kept
in files only their owner can read. The world holds every user's password (it checks them); every other process
gets a file with its own user and password only (docs/protocol.md, Security)."""

from __future__ import annotations

import json
import os
import secrets
from dataclasses import dataclass
from pathlib import Path

from swarm.process.tls import TlsFiles
from swarm.protocol.access import ROLES, WORLD, robot_user

__all__ = [
    "Credentials",
    "CredentialsError",
    "dictionary_file",
    "ensure_credentials",
    "load_credentials",
    "role_file",
    "run_users",
]

FORMAT = 1


class CredentialsError(ValueError):
    """A credentials file that is missing, unreadable or not for this run; the message names the file."""


@dataclass(frozen=True)
class Credentials:
    run_id: str
    user: str
    password: str
    users: dict[str, str] | None = None  # the world's file only: every user's password
    tls: TlsFiles | None = None  # with --tls: the CA that checks the server (and a listener's own certificate)

    @property
    def robot(self) -> str | None:
        return self.user[len("robot-") :] if self.user.startswith("robot-") else None


def role_file(directory: str | Path, user: str) -> Path:
    return Path(directory) / f"{user}.json"


def _write_private(path: Path, payload: dict) -> None:
    """Written whole, then renamed into place: a process waiting for the file (swarm agent) never reads half of it."""
    partial = path.with_name(f".{path.name}.partial")
    fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as out:
        json.dump(payload, out, indent=1)
        out.write("\n")
    os.replace(partial, path)


def ensure_credentials(directory: str | Path, run_id: str, users: list[str]) -> Path:
    """Make ``directory`` (0700) hold a file per user of ``users`` (and the world), keeping every file already
    there, and ``world.json`` with every user's password; the world's file path. Only the world (or whoever sets a
    run up) calls this: agents and recorders read their own file and never write."""
    folder = Path(directory)
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    os.chmod(folder, 0o700)
    known: dict[str, str] = {}
    for file in sorted(folder.glob("*.json")):
        try:
            data = json.loads(file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and data.get("swarm_credentials") == FORMAT and data.get("run_id") == run_id:
            known[str(data["user"])] = str(data["password"])
    for user in [WORLD, *users]:
        if user not in known:
            known[user] = secrets.token_urlsafe(24)
            if user != WORLD:
                _write_private(role_file(folder, user), _payload(run_id, user, known[user]))
    _write_private(role_file(folder, WORLD), _payload(run_id, WORLD, known[WORLD]) | {"users": known})
    return role_file(folder, WORLD)


def _payload(run_id: str, user: str, password: str) -> dict:
    return {"swarm_credentials": FORMAT, "run_id": run_id, "user": user, "password": password}


def run_users(robots: list[str]) -> list[str]:
    """Every user a run needs besides the world: each robot's agent, a recorder and a viewer."""
    return [*(robot_user(r) for r in robots), *ROLES]


def load_credentials(path: str | Path, *, run_id: str, user: str | None = None) -> Credentials:
    """The credentials in ``path`` (a file, or a directory holding ``<user>.json``), checked to be for ``run_id``
    and, if given, ``user``."""
    file = Path(path)
    if file.is_dir():
        if user is None:
            raise CredentialsError(f"{file}: a directory; name the credentials file")
        file = role_file(file, user)
    try:
        data = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CredentialsError(f"{file}: no such credentials file") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise CredentialsError(f"{file}: not a credentials file ({type(exc).__name__})") from None
    if not isinstance(data, dict) or data.get("swarm_credentials") != FORMAT:
        raise CredentialsError(f"{file}: not a swarm credentials file (format {FORMAT})")
    for field in ("run_id", "user", "password"):
        if not isinstance(data.get(field), str) or not data[field]:
            raise CredentialsError(f"{file}: field {field!r} is missing")
    if data["run_id"] != run_id:
        raise CredentialsError(f"{file}: credentials for run {data['run_id']!r}, not {run_id!r}")
    if user is not None and data["user"] != user:
        raise CredentialsError(f"{file}: credentials of {data['user']!r}, not {user!r}")
    users = data.get("users")
    if data["user"] == WORLD and not (isinstance(users, dict) and all(isinstance(v, str) for v in users.values())):
        raise CredentialsError(f"{file}: the world's credentials need every user's password ('users')")
    return Credentials(data["run_id"], data["user"], data["password"], users if data["user"] == WORLD else None)


def dictionary_file(credentials: Credentials, directory: str | Path) -> Path:
    """The users' ``user:password`` lines that Zenoh's usrpwd checks against, written privately."""
    path = Path(directory) / "users.txt"
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as out:
        out.writelines(f"{user}:{password}\n" for user, password in (credentials.users or {}).items())
    return path
