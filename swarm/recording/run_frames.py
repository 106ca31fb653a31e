"""A run's frames made in this process: from the run's protocol messages (its ``info`` and one ``state`` a tick),
the very messages a recorder logs, so an in-process run draws as its recording does. :func:`frames_of_run` runs a
seeded in-process episode and keeps them; :func:`scene_of` and :func:`frame_of` turn the messages into what
:mod:`swarm.recording.picture` draws, in float32 as a recording keeps them.
"""

from __future__ import annotations

import binascii
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from msgspec import UNSET

from swarm.protocol import Info, State
from swarm.protocol.codec import unpack_f32
from swarm.recording.picture import Frame, OccupancyPicture, Scene, Strip
from swarm.recording.run_recording import (
    HEADING_LENGTH,
    HEADING_MIN_LENGTH,
    SCAN_RANGE_SLACK,
    SHAPE_LINE,
    occupied_cells,
)

if TYPE_CHECKING:
    from swarm.core.episode import EpisodeResult
    from swarm.core.scenario import Scenario

__all__ = ["frame_of", "frames_of_run", "scene_of"]


def scene_of(info: Info) -> Scene:
    """What every frame of the run shares, from its ``info``."""
    radii = np.array([r.radius for r in info.robots], dtype=np.float32)
    cells, surface = None, np.zeros((0, 2, 2), np.float32)
    if info.map is not UNSET:
        surface = unpack_f32(info.map.segments_f32, "map.segments_f32").reshape(-1, 2, 2).astype(np.float32)
        occupied = occupied_cells(surface, info.map.origin, info.map.resolution, info.map.size)
        cells = OccupancyPicture(occupied, (float(info.map.origin[0]), float(info.map.origin[1])), info.map.resolution)
    return Scene(
        bounds=tuple(float(b) for b in info.bounds),
        robot_ids=tuple(r.id for r in info.robots),
        robot_radii=radii,
        map_cells=cells,
        map_surface=surface,
    )


def _f32(points: Sequence, width: int = 2) -> np.ndarray:
    return np.asarray(points, dtype=np.float32).reshape(-1, width)


def frame_of(info: Info, state: State) -> Frame:
    """One tick's frame from its ``state``: the robots in the info's order (NaN for one the state lacks), the
    heading arrows and the lidar returns computed as the recorder computes them (float32)."""
    slot = {r.id: k for k, r in enumerate(info.robots)}
    n = len(info.robots)
    robots = np.full((n, 2), np.nan, dtype=np.float32)
    headings = np.full((n, 2), np.nan, dtype=np.float32)
    radii = np.array([r.radius for r in info.robots], dtype=np.float32)
    length = np.maximum(HEADING_LENGTH * radii, HEADING_MIN_LENGTH)
    points, owners = [np.zeros((0, 2), np.float32)], [np.zeros(0, np.int64)]
    lidar = {r.id: r for r in info.robots if r.sensor is not UNSET and r.sensor.kind == "lidar"}
    for robot in state.robots:
        k = slot.get(robot.id)
        if k is None:
            continue  # a robot the info did not list: the recording gives it no place either
        robots[k] = robot.position
        if robot.heading is not UNSET:
            heading = np.float32(robot.heading)
            headings[k] = (length[k] * np.cos(heading), length[k] * np.sin(heading))
        if robot.scan_f32 is not UNSET and robot.heading is not UNSET and robot.id in lidar:
            returned = _scan_returns(lidar[robot.id], robot.position, robot.heading, robot.scan_f32)
            points.append(returned)
            owners.append(np.full(len(returned), k, dtype=np.int64))
    shapes = tuple(
        Strip(
            _f32(list(s.points) + ([s.points[0]] if s.closed else [])),
            max(s.thickness / 2, SHAPE_LINE),
            bool(s.detected_by),
        )
        for s in (state.shapes or ())
    )
    return Frame(
        tick=int(state.tick),
        robots=robots,
        headings=headings,
        targets=_f32([t.position for t in state.targets]),
        obstacles=_f32([o.position for o in state.obstacles]),
        obstacle_radii=np.array([o.radius for o in state.obstacles], dtype=np.float32),
        obstacle_detected=np.array([bool(o.detected_by) for o in state.obstacles], dtype=bool),
        shapes=shapes,
        scan_points=np.concatenate(points),
        scan_owners=np.concatenate(owners),
    )


def _scan_returns(robot, position: Sequence[float], heading: float, scan_f32: str) -> np.ndarray:
    """Where a lidar's beams came back (beams with no return, or a reading past the range, give no point)."""
    sensor = robot.sensor
    ranges = np.frombuffer(binascii.a2b_base64(scan_f32), dtype="<f4").astype(np.float32)  # +inf: no return
    angles = (np.float64(sensor.angle_min) + np.arange(len(ranges)) * np.float64(sensor.angle_increment)).astype(
        np.float32
    )
    reach = np.float32(robot.sensor_range * (1 + SCAN_RANGE_SLACK))
    hit = (ranges >= 0) & (ranges <= reach)
    towards = angles[hit] + np.float32(heading)
    return (np.stack([ranges[hit] * np.cos(towards), ranges[hit] * np.sin(towards)], 1) + _f32(position)).astype(
        np.float32
    )


def frames_of_run(scenario: Scenario, seed: int | None = None) -> tuple[Scene, list[Frame], EpisodeResult]:
    """A seeded in-process run of ``scenario`` to its end (as ``swarm.run`` and ``swarm bench`` make it: the same
    trajectories), with its scene and one frame per tick from 0 to the last."""
    from swarm.core.episode import run_episode
    from swarm.protocol import Mode
    from swarm.protocol.convert import state_from_world
    from swarm.session.world_messages import info_message

    run_seed = scenario.seed if seed is None else seed
    infos: list[Info] = []
    frames: list[Frame] = []

    def on_tick(world, plans=None) -> None:
        frames.append(frame_of(infos[0], state_from_world(world, world.events)))

    def on_start(world) -> None:
        infos.append(info_message(world.scenario, world, run_id="in-process", seed=run_seed, mode=Mode.LOCKSTEP))
        on_tick(world)

    episode = run_episode(scenario, run_seed, keep_trajectories=True, on_start=on_start, on_tick=on_tick)
    return scene_of(infos[0]), frames, episode
