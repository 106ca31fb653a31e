"""The one rule for the ids of a run (robots, obstacles, targets, shapes, run ids) and the ids the world gives its
occupancy map. Ids end up inside Zenoh key expressions and file names, so they hold no '/', '*', '$', '?', '#' or
spaces; the rule is the same for scenario files and for messages on the wire."""

from __future__ import annotations

import re
from collections.abc import Sequence

__all__ = ["ALL", "ID_PATTERN", "MAP_ID", "chosen", "id_ranges", "is_id", "is_map_segment_id", "map_segment_id"]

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


_NUMBERED = re.compile(r"^(.*?)(\d+)$")
MAX_RANGE = 100_000  # ids one range may name (a typo such as r0-r9999999 is refused, not expanded)


def id_ranges(text: str) -> list[str]:
    """The ids a list such as ``r0-r49,c,d3-d5`` names, in its order: ``prefix<m>-prefix<n>`` is every id from m to
    n with that prefix (zero-padded as the first is: ``r08-r10`` gives r08, r09, r10); any other part is one id.
    ValueError naming the first part that is neither, or an id named twice."""
    ids: list[str] = []
    for part in text.split(","):
        first, _, last = part.partition("-")
        a, b = _NUMBERED.match(first), _NUMBERED.match(last)
        if a and b and a.group(1) == b.group(1) and is_id(first) and is_id(last):
            ids += _expand(part, a, b)
        elif is_id(part):  # ids may hold a '-' themselves: "left-arm" is one
            ids.append(part)
        else:
            raise ValueError(f"{part!r} is neither an id nor a range such as r0-r49")
    seen: set[str] = set()
    twice = [i for i in ids if i in seen or seen.add(i)]
    if twice:
        raise ValueError(f"{twice[0]} is named twice")
    return ids


def _expand(part: str, a: re.Match, b: re.Match) -> list[str]:
    low, high = int(a.group(2)), int(b.group(2))
    if high < low:
        raise ValueError(f"{part!r} runs backwards")
    if high - low >= MAX_RANGE:
        raise ValueError(f"{part!r} names more than {MAX_RANGE} ids")
    width = len(a.group(2)) if a.group(2).startswith("0") and len(a.group(2)) > 1 else 0
    return [f"{a.group(1)}{k:0{width}d}" for k in range(low, high + 1)]
