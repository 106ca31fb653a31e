"""Circle swaps of any size: N robots evenly on a circle, each with a static target at its antipode, so every path
crosses the centre. One rule for two uses: ``swarm scenario circle-swap --robots N`` writes such a scenario file
(:func:`circle_swap_toml`), and ``--robots N`` on a scenario that declares ``scale = "circle"`` re-lays its swarm
by it (:func:`scale_circle`) instead of adding copies on a grid.

The rule: neighbours at least ``SPACING`` robot diameters apart along the circle, so the circle's radius is the
larger of the declared one (``MIN_RING`` for a new file) and N · SPACING · diameter / 2π; the bounds keep their
margin around the circle; a run's time limit grows with the circle.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from swarm.core.motion import StaticMotion
from swarm.core.scenario import Scenario, ScenarioError, TargetSpec

__all__ = ["MARGIN", "MIN_RING", "SPACING", "circle_swap_toml", "ring_radius", "ring_swap_toml", "scale_circle"]

SPACING = 2.5  # robot diameters between neighbours along the circle
MIN_RING = 8.0  # metres: a new file's smallest circle
MARGIN = 5.0  # metres of free bounds around the circle in a new file


def ring_radius(robots: int, radius: float, at_least: float = MIN_RING) -> float:
    """The circle's radius for N robots of this radius: neighbours SPACING diameters apart, at least ``at_least``."""
    return max(at_least, robots * SPACING * 2.0 * radius / (2.0 * math.pi))


def circle_swap_toml(
    robots: int,
    *,
    radius: float = 0.5,
    moving_step: float = 0.3,
    sensor_range: float = 3.0,
    planner: str | None = None,
    seed: int = 0,
    name: str | None = None,
) -> str:
    """A circle swap scenario file of N robots (the module's rule), with time for three straight crossings."""
    if robots < 2:
        raise ScenarioError(f"a circle swap needs at least 2 robots, got {robots}")
    for value, what in ((radius, "radius"), (moving_step, "moving step"), (sensor_range, "sensor range")):
        if not value > 0 or not math.isfinite(value):
            raise ScenarioError(f"a circle swap's {what} must be a number > 0, got {value}")
    ring = ring_radius(robots, radius)
    max_ticks = int(3 * 2 * ring / moving_step) + 50
    return ring_swap_toml(
        name or f"circle-swap-{robots}", robots, ring, max_ticks, radius_m=radius, step=moving_step,
        sensor_range=sensor_range, planner=planner, seed=seed,
        comment=f"{robots} robots on a circle of radius {ring:.4g} m swap to the antipodes (swarm scenario "
        "circle-swap).",
        description=f"Antipodal swap of {robots} robots on a circle: pure robot-robot avoidance.",
    )  # fmt: skip


def ring_swap_toml(
    name: str,
    robots: int,
    ring: float,
    max_ticks: int,
    *,
    radius_m: float,
    step: float,
    sensor_range: float = 3.0,
    planner: str | None = None,
    seed: int | None = None,
    comment: str | None = None,
    description: str | None = None,
) -> str:
    """The scenario text of N robots evenly on a circle of radius ``ring`` (centred at the origin), each with its
    target at the antipode; ``scale = "circle"``: ``--robots`` re-lays it by the same rule. ``comment``: a first
    line; ``description`` and ``seed``: those keys, when given."""
    edge = ring + MARGIN
    lines = [] if comment is None else [f"# {comment}"]
    lines.append(f"name = {json.dumps(name)}")
    if description is not None:
        lines.append(f"description = {json.dumps(description)}")
    if seed is not None:
        lines.append(f"seed = {seed}")
    lines += [
        f"max_ticks = {max_ticks}",
        f"bounds = [{-edge!r}, {-edge!r}, {edge!r}, {edge!r}]",
        'scale = "circle"',
        "",
        "[robot_defaults]",
        f"radius = {radius_m!r}",
        f"sensor_range = {sensor_range!r}",
        f"moving_step = {step!r}",
    ]
    if planner is not None:
        lines.append(f"planner = {json.dumps(planner)}")  # a JSON string is a TOML basic string
    for k, (x, y) in enumerate(_ring(robots, ring, (0.0, 0.0), 0.0)):
        lines += ["", "[[robots]]", f'id = "r{k}"', f"start = [{x!r}, {y!r}]", f'target = "t{k}"']
        lines += ["", "[[targets]]", f'id = "t{k}"', f"start = [{-x!r}, {-y!r}]"]
    return "\n".join(lines) + "\n"


def scale_circle(scenario: Scenario, count: int) -> Scenario:
    """``--robots N`` on a ``scale = "circle"`` scenario: N copies of its first robot (ids ``r0``…) evenly on a
    circle about the declared starts' centroid, from the first robot's angle, each with a static target ``t<k>`` at
    its antipode; the circle as declared, or wider by the module's rule (then the bounds and ``max_ticks`` grow in
    proportion). The scenario's own targets are replaced; its obstacles stay. N = the robots declared: as it is."""
    if count < 2:
        raise ScenarioError(f"{scenario.source}: --robots {count}: a circle swap needs at least 2 robots")
    declared = scenario.robots
    if count == len(declared):
        return scenario
    template = declared[0]
    starts = np.array([r.start for r in declared], dtype=float)
    centre = starts.mean(axis=0)
    declared_ring = float(np.hypot(*(starts - centre).T).mean())
    if declared_ring <= 0.0:
        raise ScenarioError(f"{scenario.source}: scale = 'circle' needs robots that start on a circle, not one point")
    ring = ring_radius(count, template.radius, at_least=declared_ring)
    first = math.atan2(*(starts[0] - centre)[::-1])
    robots, targets = [], []
    for k, (x, y) in enumerate(_ring(count, ring, centre, first)):
        robots.append(dataclasses.replace(template, id=f"r{k}", start=(x, y), target=f"t{k}"))
        antipode = (float(2 * centre[0] - x), float(2 * centre[1] - y))
        targets.append(TargetSpec(f"t{k}", StaticMotion(antipode)))
    grow = ring - declared_ring
    xmin, ymin, xmax, ymax = scenario.bounds
    changes = {"robots": tuple(robots), "targets": tuple(targets)}
    if grow > 0:
        changes["bounds"] = (xmin - grow, ymin - grow, xmax + grow, ymax + grow)
        changes["max_ticks"] = math.ceil(scenario.max_ticks * ring / declared_ring)
    return dataclasses.replace(scenario, **changes)


def _ring(count: int, ring: float, centre, first: float) -> list[tuple[float, float]]:
    points = []
    for k in range(count):
        a = first + 2 * np.pi * k / count
        points.append((float(centre[0] + ring * np.cos(a)), float(centre[1] + ring * np.sin(a))))
    return points
