"""The top view of a world as an RGB image (H, W, 3) uint8, drawn with numpy: bounds, shapes' edges, the map's
surface, obstacles, targets and robots (the learners outlined), for ``render_mode="rgb_array"``."""

from __future__ import annotations

import numpy as np

from swarm.core.simulation import World

__all__ = ["top_view"]

BACKGROUND = (250, 250, 250)
OBSTACLE = (110, 110, 120)
EDGE = (35, 35, 42)
TARGET = (240, 190, 20)
ROBOT = (31, 119, 180)
LEARNER = (214, 39, 40)


def top_view(world: World, learners: tuple[str, ...] = (), size: int = 400) -> np.ndarray:
    xmin, ymin, xmax, ymax = world.scenario.bounds
    scale = size / max(xmax - xmin, ymax - ymin)
    width, height = max(1, round((xmax - xmin) * scale)), max(1, round((ymax - ymin) * scale))
    image = np.empty((height, width, 3), np.uint8)
    image[:] = BACKGROUND
    # pixel centres in world coordinates; row 0 is the top (largest y)
    xs = xmin + (np.arange(width) + 0.5) / scale
    ys = ymax - (np.arange(height) + 0.5) / scale

    def disc(centre, radius, colour) -> None:
        x0, x1 = np.searchsorted(xs, [centre[0] - radius, centre[0] + radius])
        y0, y1 = np.searchsorted(-ys, [-(centre[1] + radius), -(centre[1] - radius)])
        if x1 <= x0 or y1 <= y0:
            return
        inside = (xs[None, x0:x1] - centre[0]) ** 2 + (ys[y0:y1, None] - centre[1]) ** 2 <= radius**2
        image[y0:y1, x0:x1][inside] = colour

    def segment(a, b, colour) -> None:
        steps = max(2, int(np.hypot(*(np.asarray(b) - a)) * scale * 2))
        t = np.linspace(0.0, 1.0, steps)[:, None]
        points = np.asarray(a) * (1 - t) + np.asarray(b) * t
        columns = ((points[:, 0] - xmin) * scale).astype(int)
        rows = ((ymax - points[:, 1]) * scale).astype(int)
        keep = (columns >= 0) & (columns < width) & (rows >= 0) & (rows < height)
        image[rows[keep], columns[keep]] = colour

    if world.shape_ids:
        for vertices, spec in zip(world.shape_outline()[1], world.scenario.shapes):
            points = np.asarray(vertices, float)
            ends = np.vstack([points[1:], points[:1]]) if spec.closed else points[1:]
            for a, b in zip(points, ends):
                segment(a, b, EDGE)
    if world.map is not None:
        for a, b in world.map.segments:
            segment(a, b, EDGE)
    for centre, radius in zip(world.obstacle_positions, world.obstacle_radii):
        disc(centre, float(radius), OBSTACLE)
    for k, centre in enumerate(world.target_positions):
        if not world.target_caught[k]:
            disc(centre, max(0.3, 2.0 / scale), TARGET)
    for i, rid in enumerate(world.robot_ids):
        radius = float(world.robot_radii[i])
        if rid in learners:
            disc(world.robot_positions[i], radius + 1.5 / scale, (0, 0, 0))
        disc(world.robot_positions[i], radius, LEARNER if rid in learners else ROBOT)
    return image
