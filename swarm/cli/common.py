"""What every verb shares: the one-line usage error, the parser class, the value types of flags, output files."""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, NoReturn

from swarm.defaults import Exit

__all__ = [
    "Parser",
    "UsageError",
    "check_writable",
    "endpoint",
    "non_negative_int",
    "positive_float",
    "positive_int",
    "robot_choice",
    "robot_id",
    "run_id",
    "some",
    "write_json",
]


class UsageError(Exception):
    """A problem with what the user asked for; printed as one line, exit code 2."""


class Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, not usage + traceback-like noise
        self.exit(Exit.USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _int_at_least(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


positive_int = _int_at_least(1)
non_negative_int = _int_at_least(0)


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def endpoint(text: str) -> str:
    from swarm.process.endpoints import EndpointError, check_endpoint

    try:
        return check_endpoint(text)
    except EndpointError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _identifier(what: str) -> Callable[[str], str]:
    def parse(text: str) -> str:
        from swarm.protocol import valid_id

        if not valid_id(text):
            raise argparse.ArgumentTypeError(f"{what} {text!r} must be 1-64 letters, digits, '_', '-', '.'")
        return text

    return parse


run_id = _identifier("run id")
robot_id = _identifier("robot id")


def robot_choice(text: str) -> str:
    """``all``, or robot ids separated by commas (``--maps r0,r3``): checked as ids here, against the run's robots
    where they are known."""
    from swarm.ids import ALL

    if text == ALL:
        return text
    for name in text.split(","):
        robot_id(name)
    return text


def check_writable(path: str | None, what: str) -> None:
    """Fail before any work if ``path`` cannot be written (its folder is created, as for reports)."""
    if path is None:
        return
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot write {what} {path}: {exc.strerror}") from None
    if target.is_dir():
        raise UsageError(f"cannot write {what} {path}: it is a directory")
    if not os.access(target.parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise UsageError(f"cannot write {what} {path}: permission denied")


def write_json(path: str | None, payload: dict[str, Any]) -> None:
    if path is None:
        return
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"cannot write report {path}: {exc.strerror}") from None


def some(names: Iterable[str], limit: int = 8) -> str:
    names = list(names)
    return ", ".join(names[:limit]) + (f", … ({len(names)} in all)" if len(names) > limit else "")
