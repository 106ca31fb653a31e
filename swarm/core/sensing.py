"""What a sensor sees: fields of view, the map's surface within range, lidar scans. Pure functions, no world state.

A disc sensor detects a body whose nearest point is within its range (and, with a field of view, within that
view); a lidar casts its beams against every body and draws its noise from the robot's own stream, robot after
robot, so a scan does not depend on which other robots are cast with it.
"""

from __future__ import annotations

import numpy as np

from swarm.geometry.raycast import apply_noise, beam_layout, cast_scans

__all__ = ["closest_on_segments", "lidar_scans", "map_nearest", "sensed_map_segments", "within_view"]


def closest_on_segments(point: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """(k, 2): the point of each segment (k, 2, 2) closest to ``point``."""
    start, edge = segments[:, 0], segments[:, 1] - segments[:, 0]
    length2 = (edge * edge).sum(axis=1)
    along = np.divide(((point - start) * edge).sum(axis=1), length2, out=np.zeros(len(edge)), where=length2 > 0)
    return start + np.clip(along, 0.0, 1.0)[:, None] * edge


def within_view(here: np.ndarray, heading, half_fov, points: np.ndarray) -> np.ndarray:
    """Which points lie within ``half_fov`` of the heading, seen from ``here`` (a point at ``here``: yes); any shapes
    that broadcast, the points' coordinates on the last axis."""
    offset = points - here
    bearing = np.arctan2(offset[..., 1], offset[..., 0]) - heading
    off_axis = np.abs((bearing + np.pi) % (2 * np.pi) - np.pi)
    return (off_axis <= half_fov + 1e-12) | (np.hypot(offset[..., 0], offset[..., 1]) < 1e-12)


def sensed_map_segments(grid_map, here: np.ndarray, reach: float, view: tuple[float, float] | None) -> np.ndarray:
    """The indices (increasing) of the map's surface segments within ``reach`` of ``here`` (and, given ``view`` =
    (heading, half field of view), within that view)."""
    near = grid_map.segments_near(here, reach)
    segments = grid_map.segments[near]
    if not len(segments):
        return np.zeros(0, dtype=np.int64)
    closest = closest_on_segments(here, segments)
    keep = np.hypot(*(closest - here).T) <= reach
    if view is not None:
        keep &= within_view(here, view[0], view[1], closest)
    return near[keep].astype(np.int64)


def map_nearest(grid_map, here: np.ndarray, reach: float) -> np.ndarray:
    """(1, 2): the nearest point of the map's surface to ``here`` (here itself if the map is out of ``reach``)."""
    near = grid_map.segments_near(here, reach)
    if not len(near):
        return here[None, :].copy()
    candidates = closest_on_segments(here, grid_map.segments[near])
    return candidates[np.argmin(np.hypot(*(candidates - here).T))][None, :]


def lidar_scans(
    robots: list[int],
    positions: np.ndarray,
    headings: np.ndarray,
    sensors: list,
    reaches: np.ndarray,
    rngs: list[np.random.Generator],
    discs: tuple[np.ndarray, np.ndarray],
    first_robot_disc: int,
    segments: tuple[np.ndarray, np.ndarray, np.ndarray],
) -> dict[int, np.ndarray]:
    """The lidar readings ((B,) float32) of each of ``robots`` (indices into the per-robot arrays), in that order:
    every beam against the discs (``discs``: centres, radii; robot k is disc ``first_robot_disc + k``, which its
    own beams skip) and the segments (origins, edges, thicknesses).

    The robots that share a beam layout and range are cast together, in one :func:`cast_scans` call: a scan is
    mostly numpy's per-call overhead. Every segment goes to every robot: the range broad phase drops the far ones.
    Each robot's noise is then drawn from its own stream, robot after robot, as when robots were cast one at a
    time."""
    groups: dict[tuple[int, float, float], list[int]] = {}
    for k in robots:
        sensor = sensors[k]
        groups.setdefault((sensor.beams, sensor.fov, float(reaches[k])), []).append(k)
    ranges: dict[int, np.ndarray] = {}
    for (beams, fov, reach), members in groups.items():
        angle_min, increment = beam_layout(beams, fov)
        scans = cast_scans(
            positions[members], headings[members], angle_min, increment, beams, reach,
            *discs, first_robot_disc + np.array(members), *segments,
        )  # fmt: skip
        ranges.update(zip(members, scans))
    readings = {}
    for k in robots:
        sensor = sensors[k]
        readings[k] = apply_noise(ranges[k], rngs[k], sensor.noise, sensor.dropout, float(reaches[k]))
    return readings
