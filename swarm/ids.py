"""The one rule for the ids of a run (robots, obstacles, targets, shapes, run ids) and the ids the world gives its
occupancy map. Ids end up inside Zenoh key expressions and file names, so they hold no '/', '*', '$', '?', '#' or
spaces; the rule is the same for scenario files and for messages on the wire."""

from __future__ import annotations

import re

__all__ = ["ID_PATTERN", "MAP_ID", "is_id", "is_map_segment_id", "map_segment_id"]

# "(?![\s\S])", not "$": Python's "$" also matches before a final "\n", which would let "r0\n" through
ID_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}(?![\s\S])"
_ID = re.compile(ID_PATTERN)

# A scenario's occupancy map is one body to the world (its collisions, detections and clearances name it MAP_ID);
# robots sense its surface as segments, each a shape named map_segment_id(k).
MAP_ID = "map"
_MAP_SEGMENT_PREFIX = MAP_ID + "."


def is_id(value: object) -> bool:
    return isinstance(value, str) and _ID.match(value) is not None


def map_segment_id(k: int) -> str:
    return f"{_MAP_SEGMENT_PREFIX}{k}"


def is_map_segment_id(value: str) -> bool:
    return value.startswith(_MAP_SEGMENT_PREFIX)
