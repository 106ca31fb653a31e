"""Every entity path a recording writes, and the colours it draws with, in one place: the recorder logs to these and
the blueprint's views point at them, so the two cannot drift apart. Paths are relative (``world/...``); a view's
origin is the path with a leading slash (:func:`origin`).

One entity per kind of thing, never one per robot: the viewer's cost grows with entity paths (a 100-robot run with
eleven paths a robot drew at under 1 frame/s), not with the instances in one batch. A robot is an instance of each
batch: instance k of ``world/robots/bodies``, ``sensors`` and ``headings`` is the k-th robot of the run's info (a
robot the info did not list comes after), at every tick; the batches whose instances vary (scan returns, SOMA
populations, waypoints) carry class id k, which the annotation context on ``world/robots`` names and colours.

The tree (``rerun rrd stats FILE`` lists it):

    world/bounds                        static box of the world's bounds
    world/obstacles                     every disc obstacle; red while any robot detects it (the paper's Fig. 5)
    world/targets                       every target (one point each, labelled)
    world/trails                        every robot's and target's path, one segment per tick
    world/robots                        the annotation context: class id k is robot k (its id and colour)
    world/robots/bodies                 every robot's disc, labelled; .../sensors their sensor ranges
    world/robots/headings               an arrow per robot
    world/robots/scans                  the lidar robots' returns this tick (class id: whose)
    world/robots/populations            every robot's last SOMA population; .../waypoints the chosen points
    world/shapes/static, /moving        boxes, polygons and walls (line strips)
    world/map/surface, world/map/occupied   a map file's surface (line strips) and its occupied cells (an image)
    map/<id>                            a chosen robot's imaginary map (Mesh3D, every k ticks) and the robot on it
                                        (Points3D), placed in a grid with the others (one 3-D view shows them all)
    metrics/<metric>                    time series, a named series per robot: distance_to_target, clearance, plan_ms
    events                              text log: detection, collision, trap escape, catch, robot lost
    bench/trajectories/robots, bench/trajectories/bodies, bench/steps, bench/summary   a bench: every run's path
                                        (Fig. 7), the obstacles' and targets' paths, steps per run (Fig. 8)
"""

from __future__ import annotations

__all__ = [
    "BENCH_BODIES",
    "BENCH_ROBOTS",
    "BENCH_STEPS",
    "BENCH_SUMMARY",
    "BENCH_TRAJECTORIES",
    "BODIES",
    "BOUNDS",
    "EVENTS",
    "HEADINGS",
    "MAPS",
    "MAP_OCCUPIED",
    "MAP_SURFACE",
    "METRICS",
    "OBSTACLES",
    "PALETTE",
    "POPULATIONS",
    "ROBOTS",
    "SCANS",
    "SENSORS",
    "SHAPES_MOVING",
    "SHAPES_STATIC",
    "TARGETS",
    "TRAILS",
    "WAYPOINTS",
    "WORLD",
    "Colour",
    "imaginary_map",
    "metric",
    "origin",
    "robot_colour",
]

WORLD = "world"
BOUNDS = "world/bounds"
OBSTACLES = "world/obstacles"
TARGETS = "world/targets"
TRAILS = "world/trails"
ROBOTS = "world/robots"
BODIES = "world/robots/bodies"
SENSORS = "world/robots/sensors"
HEADINGS = "world/robots/headings"
SCANS = "world/robots/scans"
POPULATIONS = "world/robots/populations"
WAYPOINTS = "world/robots/waypoints"
SHAPES_STATIC = "world/shapes/static"
SHAPES_MOVING = "world/shapes/moving"
MAP_SURFACE = "world/map/surface"
MAP_OCCUPIED = "world/map/occupied"
EVENTS = "events"
MAPS = "map"
METRICS = "metrics"
BENCH_TRAJECTORIES = "bench/trajectories"
BENCH_ROBOTS = "bench/trajectories/robots"
BENCH_BODIES = "bench/trajectories/bodies"
BENCH_STEPS = "bench/steps"
BENCH_SUMMARY = "bench/summary"


def metric(name: str) -> str:
    """A metric's time series, one named series per robot: ``distance_to_target``, ``clearance`` or ``plan_ms``."""
    return f"{METRICS}/{name}"


def imaginary_map(robot_id: str) -> str:
    """A robot's imaginary map: the surface (Mesh3D) and the robot on it (Points3D), one entity."""
    return f"{MAPS}/{robot_id}"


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
