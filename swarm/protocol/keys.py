"""The key expressions of a run: everything lives under ``swarm/<run_id>/`` (docs/protocol.md, Keys)."""

from __future__ import annotations

import re

__all__ = ["UNKNOWN_ROBOT", "Keys", "valid_id"]

UNKNOWN_ROBOT = "_"  # the robot named in an error about a key that names no valid robot
_ID = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")  # ids end up in key expressions and file names: no / * $ ?


def valid_id(text: object) -> bool:
    return isinstance(text, str) and _ID.fullmatch(text) is not None


class Keys:
    """Key expressions of one run, and the parsing of the per-robot ones."""

    def __init__(self, run_id: str):
        if not valid_id(run_id):
            raise ValueError(f"run id {run_id!r} must be 1-64 letters, digits, '_', '-', '.'")
        self.run_id = run_id
        self.prefix = f"swarm/{run_id}"
        self.info = f"{self.prefix}/info"
        self.state = f"{self.prefix}/state"
        self.status = f"{self.prefix}/status"
        self.world_alive = f"{self.prefix}/world/alive"
        self.recorder_alive = f"{self.prefix}/recorder/alive"

    def join(self, robot: str) -> str:
        return f"{self.prefix}/join/{robot}"

    def alive(self, robot: str) -> str:
        return f"{self.prefix}/alive/{robot}"

    def sense(self, robot: str) -> str:
        return f"{self.prefix}/sense/{robot}"

    def cmd(self, robot: str) -> str:
        return f"{self.prefix}/cmd/{robot}"

    def errors(self, robot: str) -> str:
        return f"{self.prefix}/errors/{robot}"

    def debug(self, robot: str) -> str:
        return f"{self.prefix}/debug/{robot}"

    def every(self, kind: str) -> str:
        """The wildcard over one per-robot key, e.g. ``every("cmd")`` is ``swarm/<run>/cmd/*``."""
        return f"{self.prefix}/{kind}/*"

    def robot_of(self, key: object, kind: str) -> str:
        """The robot of a per-robot key that is exactly ``swarm/<run>/<kind>/<robot>`` with a valid robot id, else
        ``"_"``: a sample put on a key expression with wildcards (``swarm/*/cmd/r0``) names no robot."""
        head = f"{self.prefix}/{kind}/"
        text = str(key)
        if not text.startswith(head):
            return UNKNOWN_ROBOT
        robot = text[len(head) :]
        return robot if valid_id(robot) else UNKNOWN_ROBOT
