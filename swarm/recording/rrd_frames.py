"""A run's frames read back from its recording (a ``.rrd`` that ``swarm run --record`` or ``swarm.run(record=...)``
wrote): the entities of :mod:`swarm.recording.entities`, one frame per tick, with rerun's own reader.

What a recording keeps is all a frame needs, in float32; what it lacks is not drawn: a robot's heading where no
arrow was logged, lidar rays where no return came back, and a map larger than the recorder's image side is the
coarser grid it logged.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from swarm.recording import entities
from swarm.recording.picture import Frame, OccupancyPicture, Scene, Strip

__all__ = ["RecordingError", "read_frames"]


class RecordingError(Exception):
    """A file that is not a run's recording, or one rerun's reader cannot read: the message says which and why."""


def _packed(colour: tuple[int, int, int, int]) -> int:
    """A colour as rerun stores it: 0xRRGGBBAA."""
    r, g, b, a = colour
    return (r << 24) | (g << 16) | (b << 8) | a


DETECTED = _packed(entities.Colour.OBSTACLE_DETECTED)


def _column(table: Any, entity: str, component: str) -> list | None:
    name = f"/{entity}:{component}"
    return table.column(name).to_pylist() if name in table.column_names else None


def _points(value: list | None, width: int = 2) -> np.ndarray:
    return np.asarray(value if value else np.zeros((0, width)), dtype=np.float32).reshape(-1, width)


def _tables(path: Path) -> Iterator[Any]:
    """The recording's static table, then (when asked for the next) its table by tick; RecordingError when rerun's
    reader cannot read the file or is not installed."""
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording")
    try:
        import rerun as rr

        store = rr.chunk.RrdReader(str(path)).stream().collect()
        for index in (None, "tick"):
            yield store.reader(index=index, contents="/world/**").to_arrow_table()
    except ImportError as exc:  # rerun's reader needs datafusion (the media extra brings it)
        raise RecordingError(
            f"reading {path} needs rerun's reader ({exc.name or exc}): pip install 'swarm-soma[media]'"
        ) from None
    except Exception as exc:  # rerun raises its own errors (ValueError, RuntimeError, ...) for a file it cannot read
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RecordingError(f"{path}: not a Rerun recording ({reason})") from None


def _scene(static: Any, path: Path) -> Scene:
    ids = _column(static, entities.BODIES, "Ellipses2D:labels")
    bounds = _column(static, entities.BOUNDS, "Boxes2D:centers")
    if not ids or not ids[0] or not bounds:
        raise RecordingError(f"{path}: not a run's recording (no {entities.BODIES} or {entities.BOUNDS} in it)")
    (cx, cy), (hx, hy) = bounds[0][0], _column(static, entities.BOUNDS, "Boxes2D:half_sizes")[0][0]
    radii = _points(_column(static, entities.BODIES, "Ellipses2D:half_sizes")[0])[:, 0]
    surface = _column(static, entities.MAP_SURFACE, "LineStrips2D:strips")
    return Scene(
        bounds=(cx - hx, cy - hy, cx + hx, cy + hy),
        robot_ids=tuple(ids[0]),
        robot_radii=radii,
        map_cells=_map_cells(static),
        map_surface=np.asarray(surface[0], dtype=np.float32).reshape(-1, 2, 2) if surface else np.zeros((0, 2, 2)),
    )


def _map_cells(static: Any) -> OccupancyPicture | None:
    """The occupied cells from the map's image: an occupied pixel is opaque, a free one transparent."""
    buffer = _column(static, entities.MAP_OCCUPIED, "Image:buffer")
    if not buffer:
        return None
    shape = _column(static, entities.MAP_OCCUPIED, "Image:format")[0][0]
    rgba = np.asarray(buffer[0][0], dtype=np.uint8).reshape(shape["height"], shape["width"], 4)
    origin = _column(static, entities.MAP_OCCUPIED, "Transform3D:translation")[0][0]
    cell = _column(static, entities.MAP_OCCUPIED, "Transform3D:scale")[0][0][0]
    return OccupancyPicture(occupied=rgba[..., 3] > 0, origin=(origin[0], origin[1]), cell=float(cell))


def _strips(strips: list, radii: list, colours: list | None) -> tuple[Strip, ...]:
    colours = colours or [0] * len(strips)
    radii = radii if len(radii) == len(strips) else radii[:1] * len(strips)
    return tuple(
        Strip(np.asarray(points, dtype=np.float32).reshape(-1, 2), float(radius), colour == DETECTED)
        for points, radius, colour in zip(strips, radii, colours)
    )


def read_frames(path: str | Path) -> tuple[Scene, list[Frame]]:
    """The scene and one frame per recorded tick (in tick order) of the run recorded in ``path``; RecordingError
    when it is no run's recording."""
    path = Path(path)
    tables = _tables(path)
    static = next(tables)
    scene = _scene(static, path)  # a run's recording, before its ticks are asked for
    timed = next(tables)
    n = len(scene.robot_ids)
    column = {
        key: _column(timed, entity, component)
        for key, entity, component in (
            ("robots", entities.BODIES, "Ellipses2D:centers"),
            ("arrows", entities.HEADINGS, "Arrows2D:vectors"),
            ("arrow_owners", entities.HEADINGS, "Arrows2D:class_ids"),
            ("targets", entities.TARGETS, "Points2D:positions"),
            ("obstacles", entities.OBSTACLES, "Ellipses2D:centers"),
            ("obstacle_radii", entities.OBSTACLES, "Ellipses2D:half_sizes"),
            ("obstacle_colours", entities.OBSTACLES, "Ellipses2D:colors"),
            ("static_colours", entities.SHAPES_STATIC, "LineStrips2D:colors"),
            ("moving_strips", entities.SHAPES_MOVING, "LineStrips2D:strips"),
            ("moving_radii", entities.SHAPES_MOVING, "LineStrips2D:radii"),
            ("moving_colours", entities.SHAPES_MOVING, "LineStrips2D:colors"),
            ("scans", entities.SCANS, "Points2D:positions"),
            ("scan_owners", entities.SCANS, "Points2D:class_ids"),
        )
    }
    static_strips = (_column(static, entities.SHAPES_STATIC, "LineStrips2D:strips") or [None])[0]
    static_radii = (_column(static, entities.SHAPES_STATIC, "LineStrips2D:radii") or [None])[0]

    def row(key: str, i: int) -> list | None:
        values = column[key]
        return None if values is None else values[i]

    frames = []
    for i, tick in enumerate(timed.column("tick").to_pylist()):
        robots = row("robots", i)
        if tick is None or robots is None:
            continue  # a row of something else (an event, a map) at a tick without the robots' state
        headings = np.full((n, 2), np.nan, dtype=np.float32)
        if row("arrows", i):
            headings[np.asarray(row("arrow_owners", i), dtype=np.int64)] = _points(row("arrows", i))
        shapes = ()
        if static_strips:
            shapes += _strips(static_strips, static_radii, row("static_colours", i))
        if row("moving_strips", i):
            shapes += _strips(row("moving_strips", i), row("moving_radii", i), row("moving_colours", i))
        frames.append(
            Frame(
                tick=int(tick),
                robots=_points(robots)[:n],
                headings=headings,
                targets=_points(row("targets", i)),
                obstacles=_points(row("obstacles", i)),
                obstacle_radii=_points(row("obstacle_radii", i))[:, 0],
                obstacle_detected=np.asarray(row("obstacle_colours", i) or [], dtype=np.int64) == DETECTED,
                shapes=shapes,
                scan_points=_points(row("scans", i)),
                scan_owners=np.asarray(row("scan_owners", i) or [], dtype=np.int64),
            )
        )
    if not frames:
        raise RecordingError(f"{path}: a run's recording without a single tick of the robots' state")
    return scene, frames
