"""The one rule for the ids of a run (robots, obstacles, targets, shapes, run ids) and the ids the world gives its
occupancy map. Ids end up inside Zenoh key expressions and file names, so they hold no '/', '*', '$', '?', '#' or
spaces; the rule is the same for scenario files and for messages on the wire."""

from __future__ import annotations

import re
from collections.abc import Sequence

__all__ = ["ALL", "ID_PATTERN", "MAP_ID", "chosen", "is_id", "is_map_segment_id", "map_segment_id"]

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


ALL = "all"  # a choice of ids (``--maps``) that names every one


def chosen(ids: Sequence[str], choice: str | None, default: int) -> list[str]:
    """The ids that a choice such as ``--maps`` names, in the order of ``ids``: ``all`` every one, ``a,b`` those
    (ValueError naming the first that ``ids`` lacks), None the first ``default``."""
    if choice is None:
        return list(ids[:default])
    if choice == ALL:
        return list(ids)
    named = choice.split(",")
    unknown = [name for name in named if name not in ids]
    if unknown:
        raise ValueError(f"no robot {unknown[0]}")
    return [i for i in ids if i in set(named)]
