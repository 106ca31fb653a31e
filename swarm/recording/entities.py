"""Every entity path a recording writes, and the colours it draws with, in one place: the recorder logs to these and
the blueprint's views point at them, so the two cannot drift apart. Paths are relative (``world/...``); a view's
origin is the path with a leading slash (:func:`origin`).

The tree (``rerun rrd stats FILE`` lists it):

    world/bounds                        static box of the world's bounds
    world/obstacles                     every disc obstacle; red while any robot detects it (the paper's Fig. 5)
    world/targets/<id>                  each target
    world/trails                        every robot's and target's path, one segment per tick
    world/robots/<id>/body              the robot's disc; .../sensor its sensor range; .../heading an arrow
    world/robots/<id>/population        its last SOMA population; .../waypoint the chosen point
    world/robots/<id>/scan              a lidar robot's returns this tick
    world/shapes/static, /moving        boxes, polygons and walls (line strips)
    world/map/surface, world/map/occupied   a map file's surface (line strips) and its occupied cells (an image)
    map/<id>, map/<id>/robot            the robot's own imaginary map (Mesh3D, every k ticks) and the robot on it
    metrics/<metric>/<id>               time series: distance_to_target, clearance, plan_ms
    events                              text log: detection, collision, trap escape, catch, robot lost
    bench/trajectories/..., bench/steps, bench/summary   a bench: every run's path (Fig. 7), steps per run (Fig. 8)
"""

from __future__ import annotations

__all__ = [
    "BENCH_STEPS",
    "BENCH_SUMMARY",
    "BENCH_TRAJECTORIES",
    "BOUNDS",
    "EVENTS",
    "MAP_OCCUPIED",
    "MAP_SURFACE",
    "METRICS",
    "OBSTACLES",
    "PALETTE",
    "SHAPES_MOVING",
    "SHAPES_STATIC",
    "TRAILS",
    "WORLD",
    "Colour",
    "imaginary_map",
    "metric",
    "origin",
    "robot",
    "robot_colour",
    "target",
]

WORLD = "world"
BOUNDS = "world/bounds"
OBSTACLES = "world/obstacles"
TRAILS = "world/trails"
SHAPES_STATIC = "world/shapes/static"
SHAPES_MOVING = "world/shapes/moving"
MAP_SURFACE = "world/map/surface"
MAP_OCCUPIED = "world/map/occupied"
EVENTS = "events"
METRICS = "metrics"
BENCH_TRAJECTORIES = "bench/trajectories"
BENCH_STEPS = "bench/steps"
BENCH_SUMMARY = "bench/summary"


def robot(robot_id: str, part: str) -> str:
    """One of a robot's entities: ``body``, ``sensor``, ``heading``, ``population``, ``waypoint`` or ``scan``."""
    return f"world/robots/{robot_id}/{part}"


def target(target_id: str) -> str:
    return f"world/targets/{target_id}"


def metric(name: str, robot_id: str | None = None) -> str:
    """A metric's time series of one robot, or (no robot) the metric's folder, which one plot shows."""
    return f"{METRICS}/{name}" if robot_id is None else f"{METRICS}/{name}/{robot_id}"


def imaginary_map(robot_id: str, part: str | None = None) -> str:
    """A robot's imaginary map (the surface), or a part drawn on it (``robot``)."""
    return f"map/{robot_id}" if part is None else f"map/{robot_id}/{part}"


def origin(path: str) -> str:
    """A view's origin for an entity path."""
    return "/" + path


class Colour:
    """RGBA of what every recording draws the same way (robots take theirs from the palette, by order)."""

    OBSTACLE_DETECTED = (220, 50, 47, 255)
    OBSTACLE = (110, 110, 120, 255)
    TARGET = (240, 190, 20, 255)
    SENSOR = (90, 160, 230, 255)
    POPULATION = (160, 160, 160, 255)
    WAYPOINT = (20, 200, 90, 255)
    MAP_FILL = (85, 85, 95, 255)
    MAP_SURFACE = (35, 35, 42, 255)


PALETTE = [  # robot k has PALETTE[k % 8]
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
    (188, 189, 34),
]


def robot_colour(k: int) -> tuple[int, int, int, int]:
    """The k-th robot's colour (in the scenario's order), the same in every view and recording."""
    return (*PALETTE[k % len(PALETTE)], 255)
