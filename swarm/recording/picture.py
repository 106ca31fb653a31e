"""The top view of a run as RGB images, one per tick: a pure function of the run's scene (what never changes) and
its frames (what each tick shows), drawn with Pillow. No file is read or written here: a recording
(:mod:`swarm.recording.rrd_frames`) and an in-process run (:mod:`swarm.recording.run_frames`) each make the
frames, and :mod:`swarm.recording.media` writes the images.

The view is fitted once to the scenario's bounds, the same for every frame, y up: :meth:`View.pixel` is the one
world-to-pixel transform, which the tests use to find each robot where its trajectory says it is.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, field

import numpy as np
from PIL import Image, ImageDraw

from swarm.recording import entities

__all__ = ["Frame", "OccupancyPicture", "Scene", "Strip", "View", "draw_frames", "selected_ticks"]

BACKGROUND = (250, 250, 250)
BOUNDS_EDGE = (80, 80, 80)
TEXT = (60, 60, 60)
TRAIL_FADE = 0.55  # a trail is its body's colour this far towards the background: under the bodies, yet visible
RAY_FADE = 0.7
TARGET_RADIUS = 0.4  # metres, as the recording draws targets
MIN_BODY_PIXELS = 2.0  # a robot stays a visible dot in a large world on a small image
MIN_TARGET_PIXELS = 3.0
HEADING_FROM = 0.5  # body radii: the heading line starts off the centre, so the centre pixel keeps the robot's colour


@dataclass(frozen=True)
class Strip:
    """A box, polygon or wall: its points (K, 2) in metres (a closed one repeats its first point at the end), how
    thick it is drawn and whether a robot senses it now."""

    points: np.ndarray
    half_width: float
    detected: bool = False


@dataclass(frozen=True)
class OccupancyPicture:
    """A map file's occupied cells: ``occupied`` (rows, columns) bool, row 0 at the bottom, each pixel a square of
    ``cell`` metres from ``origin`` (the grid's lower-left corner)."""

    occupied: np.ndarray
    origin: tuple[float, float]
    cell: float


@dataclass(frozen=True)
class Scene:
    """What every frame of a run shares: the bounds, the robots (in instance order: robot k is row k of every
    frame's arrays) and the map, if the scenario has one."""

    bounds: tuple[float, float, float, float]
    robot_ids: tuple[str, ...]
    robot_radii: np.ndarray  # (N,) metres
    map_cells: OccupancyPicture | None = None
    map_surface: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 2), np.float32))  # (K, 2, 2) segments

    def colour(self, k: int) -> tuple[int, int, int]:
        return entities.robot_colour(k)[:3]


@dataclass(frozen=True)
class Frame:
    """One tick: where every body is. Positions are float32 (as a recording keeps them), NaN for a robot not in
    the run at that tick; ``headings`` are the arrows' vectors (NaN: no heading); ``scan_points`` the lidar returns,
    each of the robot ``scan_owners`` says."""

    tick: int
    robots: np.ndarray  # (N, 2)
    headings: np.ndarray  # (N, 2)
    targets: np.ndarray  # (M, 2)
    obstacles: np.ndarray  # (K, 2)
    obstacle_radii: np.ndarray  # (K,)
    obstacle_detected: np.ndarray  # (K,) bool
    shapes: tuple[Strip, ...] = ()
    scan_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), np.float32))
    scan_owners: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))


@dataclass(frozen=True)
class View:
    """The world's bounds fitted to an image whose longer side is ``size`` pixels (both sides even, as H.264's
    colour planes need), y up."""

    bounds: tuple[float, float, float, float]
    size: int

    @property
    def scale(self) -> float:
        xmin, ymin, xmax, ymax = self.bounds
        return self.size / max(xmax - xmin, ymax - ymin)

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of every image."""
        xmin, ymin, xmax, ymax = self.bounds
        width, height = (max(2, 2 * -(-round(side * self.scale) // 2)) for side in (xmax - xmin, ymax - ymin))
        return height, width

    def pixel(self, points: np.ndarray) -> np.ndarray:
        """(..., 2) metres → (..., 2) pixel coordinates (column, row), row 0 at the top; pixel (c, r) covers
        [c, c+1) × [r, r+1), so ``floor`` of the result is the pixel a point falls in."""
        points = np.asarray(points, dtype=np.float64)
        xmin, _, _, ymax = self.bounds
        return np.stack([(points[..., 0] - xmin) * self.scale, (ymax - points[..., 1]) * self.scale], axis=-1)


def selected_ticks(ticks: Sequence[int], every: int) -> list[int]:
    """Every ``every``-th tick from the first, and the last one always (so the picture ends where the run did)."""
    chosen = [t for i, t in enumerate(ticks) if i % every == 0]
    if ticks and chosen[-1] != ticks[-1]:
        chosen.append(ticks[-1])
    return chosen


def draw_frames(
    scene: Scene, frames: Iterable[Frame], *, size: int = 480, lidar: bool = False, every: int = 1
) -> Iterator[np.ndarray]:
    """One (H, W, 3) uint8 image per chosen frame (every ``every``-th, and the last); each draws the trails of
    every frame before it, chosen or not."""
    frames = list(frames)
    view = View(scene.bounds, size)
    background = _background(scene, view)
    chosen = set(selected_ticks([f.tick for f in frames], every))
    # (frames, bodies, 2): every robot and target in pixels at every tick, laid end to end; a frame's trails are
    # the rows up to it
    paths = np.stack([view.pixel(np.concatenate([f.robots, f.targets])) for f in frames]) if frames else None
    for i, frame in enumerate(frames):
        if frame.tick in chosen:
            yield np.asarray(_draw(scene, view, background.copy(), frame, paths[: i + 1], lidar))


def _fade(colour: Sequence[int], towards: float) -> tuple[int, int, int]:
    return tuple(round(c + (b - c) * towards) for c, b in zip(colour[:3], BACKGROUND))


def _background(scene: Scene, view: View) -> Image.Image:
    """What no frame changes: the background, the map's occupied cells and its boundary, the bounds' edge."""
    height, width = view.shape
    pixels = np.empty((height, width, 3), np.uint8)
    pixels[:] = BACKGROUND
    if scene.map_cells is not None:
        cells = scene.map_cells
        xmin, _, _, ymax = view.bounds  # each pixel's centre in metres, then the grid cell it falls in
        xs = xmin + (np.arange(width) + 0.5) / view.scale
        ys = ymax - (np.arange(height) + 0.5) / view.scale
        columns = np.floor((xs - cells.origin[0]) / cells.cell).astype(np.int64)
        rows = np.floor((ys - cells.origin[1]) / cells.cell).astype(np.int64)
        rows_in = (rows >= 0) & (rows < cells.occupied.shape[0])
        columns_in = (columns >= 0) & (columns < cells.occupied.shape[1])
        occupied = np.zeros((height, width), dtype=bool)
        occupied[np.ix_(rows_in, columns_in)] = cells.occupied[np.ix_(rows[rows_in], columns[columns_in])]
        pixels[occupied] = entities.Colour.MAP_FILL[:3]
    image = Image.fromarray(pixels)
    pen = ImageDraw.Draw(image)
    for a, b in view.pixel(scene.map_surface):
        pen.line([tuple(a), tuple(b)], fill=entities.Colour.MAP_SURFACE[:3], width=1)
    pen.rectangle([0, 0, width - 1, height - 1], outline=BOUNDS_EDGE, width=1)
    return image


def _disc(pen: ImageDraw.ImageDraw, centre: np.ndarray, radius: float, colour: Sequence[int]) -> None:
    x, y = centre
    pen.ellipse([x - radius, y - radius, x + radius, y + radius], fill=tuple(colour[:3]))


def _draw(scene: Scene, view: View, image: Image.Image, frame: Frame, trails: np.ndarray, lidar: bool) -> Image.Image:
    pen = ImageDraw.Draw(image)
    robots, n = len(frame.robots), len(frame.robots) + len(frame.targets)
    colours = [scene.colour(k) for k in range(robots)] + [entities.Colour.TARGET[:3]] * (n - robots)
    for k in range(n):  # trails first: everything else is drawn over them
        path = trails[:, k]
        path = path[np.isfinite(path).all(axis=1)]
        if len(path) > 1:
            pen.line([tuple(p) for p in path], fill=_fade(colours[k], TRAIL_FADE), width=2)
    for centre, radius, detected in zip(view.pixel(frame.obstacles), frame.obstacle_radii, frame.obstacle_detected):
        colour = entities.Colour.OBSTACLE_DETECTED if detected else entities.Colour.OBSTACLE
        _disc(pen, centre, float(radius) * view.scale, colour)
    for strip in frame.shapes:
        colour = entities.Colour.OBSTACLE_DETECTED if strip.detected else entities.Colour.OBSTACLE
        width = max(1, round(2 * strip.half_width * view.scale))
        pen.line([tuple(p) for p in view.pixel(strip.points)], fill=colour[:3], width=width, joint="curve")
    for centre in view.pixel(frame.targets):
        if np.isfinite(centre).all():
            _disc(pen, centre, max(TARGET_RADIUS * view.scale, MIN_TARGET_PIXELS), entities.Colour.TARGET)
    centres = view.pixel(frame.robots)
    if lidar:
        for owner, end in zip(frame.scan_owners, view.pixel(frame.scan_points)):
            if np.isfinite(centres[owner]).all():
                pen.line([tuple(centres[owner]), tuple(end)], fill=_fade(colours[owner], RAY_FADE), width=1)
    radii = np.maximum(np.asarray(scene.robot_radii, dtype=np.float64) * view.scale, MIN_BODY_PIXELS)
    placed = [k for k in range(robots) if np.isfinite(centres[k]).all()]
    for k in placed:  # labels beneath every body: a label never hides a robot
        x, y = centres[k]
        pen.text((x + radii[k] + 1, y - radii[k] - 10), scene.robot_ids[k], fill=TEXT)
    for k in placed:
        _disc(pen, centres[k], radii[k], colours[k])
        vector = frame.headings[k]
        if np.isfinite(vector).all():
            direction = vector * np.array([1.0, -1.0]) * view.scale  # y up in the world, down in the image
            start = centres[k] + direction * (HEADING_FROM * radii[k] / max(np.hypot(*direction), 1e-9))
            pen.line([tuple(start), tuple(centres[k] + direction)], fill=(20, 20, 20), width=2)
    pen.text((4, 3), f"tick {frame.tick}", fill=TEXT)
    return image
