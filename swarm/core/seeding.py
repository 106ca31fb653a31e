"""Seeds: one independent, reproducible random stream per (run seed, robot id).

An agent process rebuilds its own stream from the two values alone, so in-process and multi-process runs
draw the very same numbers.
"""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["robot_rng", "stream_key"]


def stream_key(name: str) -> int:
    return zlib.crc32(name.encode("utf-8"))


def robot_rng(seed: int, robot_id: str) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=(stream_key(robot_id),)))
