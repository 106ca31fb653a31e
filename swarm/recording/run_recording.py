"""A run's recording, logged from its protocol messages: ``info`` once, then ``state`` and the robots' planning
data as they come. Per-tick rows are buffered and sent in columns (``send_columns``) at each flush, so recording
costs little CPU next to the robots it records."""

from __future__ import annotations

import binascii
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import rerun as rr
from msgspec import UNSET

from swarm import defaults
from swarm.core.kinds import EventKind
from swarm.geometry.map_files import MAX_SIDE
from swarm.ids import chosen
from swarm.protocol import Error, Info, ProtocolError, RobotState, ShapeState, State, Status
from swarm.protocol.codec import unpack_f32
from swarm.protocol.convert import DebugData
from swarm.protocol.messages import InfoMap
from swarm.recording import entities
from swarm.recording.blueprint import map_places, run_blueprint
from swarm.recording.intake import GAP_CAUSE
from swarm.recording.stream import RecordingFile

__all__ = ["RunRecorder", "warm_up"]

SHAPE_LINE = 0.04  # metres: how thick a polygon's outline is drawn
HEADING_LENGTH = 1.5  # robot radii: the arrow pokes out of the body, so it shows on small and large robots alike
HEADING_MIN_LENGTH = 0.3  # metres
HEADING_LINE = 0.04  # metres: the arrow's half thickness
SCAN_POINT = -2.0  # UI points (negative radius): a return stays a visible dot at any zoom, from 1 m to a 50 m map
SCAN_ALPHA = 200  # returns in the robot's colour, a little see-through where 360 beams pile up on a wall
SCAN_RANGE_SLACK = 1e-5  # relative: a float32 reading at the very end of the range may round just past it
MAP_SURFACE_LINE = -0.75  # UI points: the boundary stays a thin line however far the view zooms out
MAP_FILL_ORDER = -20.0  # beneath everything (images default to -10)
MAP_SURFACE_ORDER = 5.0  # above the fill, beneath robots, obstacles and shapes (2-D shapes default to 10, lines 20)
# Below 1 on purpose: rerun 0.46 blends an image only when its opacity is under 1; at 1 it draws the free cells'
# transparent pixels black (seen in its web viewer)
MAP_FILL_OPACITY = 0.9
MAP_IMAGE_SIDE = 2048  # pixels: a larger grid is drawn coarser (a pixel occupied if any of its cells is)
EVENT_TEXT = {
    EventKind.DETECT: "{robot} detected obstacle {other}",
    EventKind.COLLISION: "COLLISION: {robot} with {other} ({detail})",
    EventKind.CATCH: "{robot} caught target {other}",
    EventKind.LOST: "{robot} lost (its agent is gone)",
    EventKind.REJOIN: "{robot} rejoined",
    EventKind.ABSENT: "{robot} never joined",
}
EVENT_LEVEL = {EventKind.COLLISION: "ERROR", EventKind.LOST: "WARN", EventKind.ABSENT: "WARN", EventKind.CATCH: "INFO"}


def warm_up() -> None:
    """What rerun and pyarrow defer to their first use (pyarrow imports pandas, when installed, on its first array:
    ~170 ms measured here), done ahead, off the critical path."""
    rr.TimeColumn("tick", sequence=[0])
    run_blueprint(["r"], defaults.MAP_HALF_WIDTH)


class _ColumnBuffer:
    """Rows waiting to be sent with ``send_columns``: joined into one call per entity and flush (a ``log`` call
    costs ~50 µs; a row sent in columns, a few)."""

    def __init__(self) -> None:
        self.rows: dict[str, tuple[type, list[int], list[int], dict[str, list]]] = {}

    def add(self, entity: str, archetype: type, tick: int, count: int, **fields: Any) -> None:
        """One row of ``count`` instances; each field holds ``count`` items (a list, or an array of ``count`` rows)."""
        entry = self.rows.get(entity)
        if entry is None:
            entry = self.rows[entity] = (archetype, [], [], {name: [] for name in fields})
        entry[1].append(tick)
        entry[2].append(count)
        for name, value in fields.items():
            entry[3][name].append(value)

    def send(self, rec: rr.RecordingStream, dt: float) -> None:
        for entity, (archetype, ticks, lengths, fields) in self.rows.items():
            if not ticks:
                continue
            steps = np.asarray(ticks, dtype=np.int64)
            indexes = [rr.TimeColumn("tick", sequence=steps), rr.TimeColumn("sim_time", duration=steps * dt)]
            joined = {name: np.concatenate([np.asarray(v) for v in values]) for name, values in fields.items()}
            columns = archetype.columns(**joined).partition(lengths)
            rec.send_columns(entity, indexes=indexes, columns=columns)
            ticks.clear()
            lengths.clear()
            for values in fields.values():
                values.clear()


_TRIANGLES: dict[int, np.ndarray] = {}
_NO_CLASSES = np.zeros(0, dtype=np.uint16)


def _triangles(n: int) -> np.ndarray:
    if n not in _TRIANGLES:
        i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
        a = (i * n + j).ravel()
        triangles = np.concatenate([np.stack([a, a + 1, a + n], 1), np.stack([a + 1, a + n + 1, a + n], 1)])
        _TRIANGLES[n] = triangles.astype(np.uint32)
    return _TRIANGLES[n]


def occupied_cells(segments: np.ndarray, origin: Sequence[float], resolution: float, size: Sequence[int]) -> np.ndarray:
    """(height, width) bool, row 0 at the bottom: the occupied cells of a grid whose exact boundary is ``segments``
    ((K, 2, 2) metres, axis-aligned, along cell edges). Walking a row from its left edge, each vertical boundary
    edge crossed toggles between free and occupied (the area outside the grid is free), so the cells follow from the
    boundary by parity. Raises ValueError if a segment is not on the grid's edges."""
    width, height = int(size[0]), int(size[1])
    cells = (np.asarray(segments, dtype=np.float64) - np.asarray(origin, dtype=np.float64)) / resolution
    snapped = np.rint(cells)
    # float32 ends far from the origin (a map at UTM-like coordinates) are off by far less than this
    if len(cells) and float(np.abs(cells - snapped).max()) > 0.25:
        raise ValueError("segments off the grid's cell edges")
    snapped = snapped.astype(np.int64)
    (x0, y0), (x1, y1) = snapped[:, 0].T, snapped[:, 1].T
    if len(cells) and (
        min(x0.min(), x1.min(), y0.min(), y1.min()) < 0
        or max(x0.max(), x1.max()) > width
        or max(y0.max(), y1.max()) > height
    ):
        raise ValueError("segments outside the grid")
    if np.any((x0 != x1) & (y0 != y1)):
        raise ValueError("a segment that is not axis-aligned")
    vertical = (x0 == x1) & (y0 != y1)
    column, low, high = x0[vertical], np.minimum(y0, y1)[vertical], np.maximum(y0, y1)[vertical]
    # Only parities matter, so they are running XORs of bytes (a sum would need 4-byte integers: 1 GB on the largest
    # grids). edges[r, c]: whether a vertical boundary edge lies on the grid line x = c across row r, each segment
    # toggling it on at its lower end and off at its upper end; a cell is occupied if an odd number lie left of it.
    edges = np.zeros((height + 1, width + 1), dtype=np.uint8)
    np.bitwise_xor.at(edges, (low, column), 1)
    np.bitwise_xor.at(edges, (high, column), 1)
    np.bitwise_xor.accumulate(edges, axis=0, out=edges)
    np.bitwise_xor.accumulate(edges, axis=1, out=edges)
    return edges[:height, :width].astype(bool)


@dataclass(frozen=True)
class _ScanLayout:
    """Several robots' beams end to end: for each beam, the robot it is of (an index into the robots), its angle from
    that robot's heading and the longest reading it may have."""

    owner: np.ndarray
    angles: np.ndarray
    reach: np.ndarray
    classes: np.ndarray  # each robot's class id (its instance)


def _robot_classes(ids: Sequence[str], alpha: int) -> rr.AnnotationContext:
    """Class id k: the k-th robot, its id as the label and its colour (with ``alpha``)."""
    return rr.AnnotationContext(
        [rr.AnnotationInfo(id=k, label=rid, color=(*entities.robot_colour(k)[:3], alpha)) for k, rid in enumerate(ids)]
    )


class _Instances:
    """The ids of one kind of body in instance order: the info's first, then any that a state brings and the info
    did not list. Instance k of a batch (``world/robots/bodies``...) is ``ids[k]`` at every tick, so selecting an
    instance in the viewer selects one robot for the whole run."""

    def __init__(self, ids: Sequence[str]):
        self.ids: list[str] = []
        self.slot: dict[str, int] = {}
        self.add(ids)

    def add(self, ids: Sequence[str]) -> bool:
        """Whether any of ``ids`` was new (and is now the last instance)."""
        new = [i for i in dict.fromkeys(ids) if i not in self.slot]
        for i in new:
            self.slot[i] = len(self.ids)
            self.ids.append(i)
        return bool(new)

    def slots(self, ids: Sequence[str]) -> np.ndarray:
        return np.fromiter((self.slot[i] for i in ids), dtype=np.int64, count=len(ids))

    def spread(self, ids: Sequence[str], values: Any, dtype: Any = np.float32) -> np.ndarray:
        """``values`` (one row each of ``ids``) laid out in instance order; instances missing from ``ids`` get
        NaN. A state of our world lists every body in the info's order, so that case is a plain copy."""
        values = np.asarray(values, dtype=dtype)
        if len(ids) == len(self.ids) and list(ids) == self.ids:
            return values
        out = np.full((len(self.ids), *values.shape[1:]), np.nan, dtype=dtype)
        out[self.slots(ids)] = values
        return out


class _PlanningRows:
    """The robots' planning data, one row per tick for all robots. Each robot's data of a tick arrives on its own
    (attached to the next state, or a later one when its command was late), so a tick's row is sent once the
    state ``SETTLE`` ticks later has arrived; a robot's data that comes later still is added to its tick's row,
    and the whole row is sent again (the later row at a time is the one the viewer shows), for ``RECALL`` ticks."""

    SETTLE = 2
    RECALL = 64

    def __init__(self) -> None:
        self.ticks: dict[int, dict[int, DebugData]] = {}  # tick -> robot's instance -> its data
        self.unsent: set[int] = set()
        self.newest = -1  # the newest state's tick

    def add(self, slot: int, debug: DebugData) -> None:
        if debug.tick < self.newest - self.RECALL:
            return  # its tick's row is long sent and forgotten: the robot's data is missing there
        self.ticks.setdefault(debug.tick, {})[slot] = debug
        self.unsent.add(debug.tick)

    def ready(self, newest: int) -> list[tuple[int, dict[int, DebugData]]]:
        """The rows to send now that the state of tick ``newest`` is in (and the oldest ones are forgotten)."""
        self.newest = max(self.newest, newest)
        due = sorted(t for t in self.unsent if t <= self.newest - self.SETTLE)
        return self._take(due)

    def rest(self) -> list[tuple[int, dict[int, DebugData]]]:
        return self._take(sorted(self.unsent))

    def _take(self, due: list[int]) -> list[tuple[int, dict[int, DebugData]]]:
        self.unsent.difference_update(due)
        rows = [(t, self.ticks[t]) for t in due]
        for t in [t for t in self.ticks if t < self.newest - self.RECALL]:
            del self.ticks[t]
        return rows


class RunRecorder:
    def __init__(
        self,
        path: str,
        info: Info,
        *,
        viewer_port: int | None = None,
        maps: str | None = None,
        map_half_width: float = defaults.MAP_HALF_WIDTH,
    ):
        """``maps`` chooses whose imaginary maps are recorded (``all``, ``a,b``; None: the first
        ``defaults.MAPS_RECORDED``); ValueError if it names a robot the info lacks."""
        self.info = info
        self.robots = _Instances([r.id for r in info.robots])
        self.targets = _Instances([t.id for t in info.targets])
        mapped = chosen(self.robots.ids, maps, defaults.MAPS_RECORDED)
        self.mapped = set(mapped)
        self.map_half_width = map_half_width
        blueprint = run_blueprint(mapped, map_half_width)
        self.file = RecordingFile(path, "swarm", info.run_id, blueprint, viewer_port=viewer_port)
        self.rec = self.file.rec
        for rid, (x, y) in map_places(mapped, map_half_width).items():
            self.rec.log(entities.imaginary_map(rid), rr.Transform3D(translation=[x, y, 0.0]), static=True)
        self.radius = {r.id: float(r.radius) for r in info.robots}
        self._sensor_range = {r.id: float(r.sensor_range) for r in info.robots}
        self._last: dict[str, tuple[float, float]] = {}  # robot or target -> where it was at the last state
        self.dt = float(info.dt)
        self.buffer = _ColumnBuffer()
        self.planning = _PlanningRows()
        self._styled: set[str] = set()
        self._mesh_cells: dict[str, int] = {}  # robot -> the grid size its static triangles are for
        self._mesh_warned: set[str] = set()
        self._moving_shapes = {shape.id for shape in (info.shapes or ()) if shape.moving}
        # lidar robots: each beam's angle from the heading, and the range no reading may exceed
        self._beam_angles = {
            r.id: np.float64(r.sensor.angle_min) + np.arange(int(r.sensor.beams)) * np.float64(r.sensor.angle_increment)
            for r in info.robots
            if r.sensor is not UNSET and r.sensor.kind == "lidar" and r.sensor.beams is not UNSET
        }
        self._scan_warned: set[str] = set()
        self._scan_layouts: dict[tuple[str, ...], _ScanLayout] = {}
        self._map_problems: list[str] = []  # said in the event log at tick 0
        self._log_static()

    @property
    def viewer_error(self) -> str | None:
        return self.file.viewer_error

    def _colour(self, rid: str) -> tuple[int, int, int, int]:
        return entities.robot_colour(self.robots.slot[rid])

    def _time(self, tick: int) -> None:
        self.rec.set_time("tick", sequence=tick)
        self.rec.set_time("sim_time", duration=tick * self.dt)

    def _style(self, entity: str, make: Callable[[], Any]) -> None:
        """Constant properties (colour, radius, label) once, static, instead of on every row (``make`` builds them,
        the first time only). Never a component that also has timed rows: a static value hides its timed ones."""
        if entity not in self._styled:
            self._styled.add(entity)
            self.rec.log(entity, make(), static=True)

    def _log_static(self) -> None:
        xmin, ymin, xmax, ymax = self.info.bounds
        self.rec.log(
            entities.BOUNDS,
            rr.Boxes2D(
                centers=[[(xmin + xmax) / 2, (ymin + ymax) / 2]],
                half_sizes=[[(xmax - xmin) / 2, (ymax - ymin) / 2]],
                colors=[(80, 80, 80, 255)],
            ),
            static=True,
        )
        self.rec.log(entities.TRAILS, rr.LineStrips2D.from_fields(radii=[0.05]), static=True)
        if self.info.map is not UNSET:
            self._log_occupancy_map(self.info.map)
        if self.info.obstacles:
            labels = [o.id for o in self.info.obstacles]
            self.rec.log(entities.OBSTACLES, rr.Ellipses2D.from_fields(labels=labels, line_radii=[0.05]), static=True)
        for entity, style in (
            (entities.POPULATIONS, rr.Points2D.from_fields(radii=[0.03], colors=[entities.Colour.POPULATION])),
            (entities.WAYPOINTS, rr.Points2D.from_fields(radii=[0.08], colors=[entities.Colour.WAYPOINT])),
            (entities.HEADINGS, rr.Arrows2D.from_fields(radii=[HEADING_LINE])),
            (entities.SCANS, rr.Points2D.from_fields(radii=[SCAN_POINT])),
        ):
            self.rec.log(entity, style, static=True)
        self._log_robot_styles()
        self._log_target_styles()
        # At tick 0, not static: a static event log would hide every later event.
        self._time(0)
        self._text(
            f"run {self.info.run_id}: scenario {self.info.scenario}, {len(self.robots.ids)} robot(s), "
            f"seed {self.info.seed}",
            "INFO",
        )
        for problem in self._map_problems:
            self._text(problem, "WARN")

    def _log_robot_styles(self) -> None:
        """What every robot batch draws each robot with, static, one item per instance: logged again (replacing
        the last) when a state brings a robot the info did not list."""
        ids = self.robots.ids
        colours = [entities.robot_colour(k) for k in range(len(ids))]
        radii = np.array([self.radius.get(rid, 0.0) for rid in ids], dtype=np.float32)
        reach = np.array([self._sensor_range.get(rid, 0.0) for rid in ids], dtype=np.float32)
        # class id k names and colours robot k wherever an instance carries it (scans, populations, waypoints)
        self.rec.log(entities.ROBOTS, _robot_classes(ids, 255), static=True)
        self.rec.log(entities.SCANS, _robot_classes(ids, SCAN_ALPHA), static=True)
        self.rec.log(
            entities.BODIES,
            rr.Ellipses2D.from_fields(
                half_sizes=np.stack([radii, radii], 1),
                colors=colours,
                labels=ids,
                class_ids=np.arange(len(ids), dtype=np.uint16),
                line_radii=[0.06],
            ),
            static=True,
        )
        self.rec.log(
            entities.SENSORS,
            rr.Ellipses2D.from_fields(
                half_sizes=np.stack([reach, reach], 1), colors=[entities.Colour.SENSOR], line_radii=[0.02]
            ),
            static=True,
        )
        self._heading_length = np.maximum(HEADING_LENGTH * radii, HEADING_MIN_LENGTH)
        for name in ("distance_to_target", "clearance", "plan_ms"):
            self.rec.log(entities.metric(name), rr.SeriesLines(colors=colours, names=ids), static=True)

    def _log_target_styles(self) -> None:
        if self.targets.ids:
            self.rec.log(
                entities.TARGETS,
                rr.Points2D.from_fields(radii=[0.4], colors=[entities.Colour.TARGET], labels=self.targets.ids),
                static=True,
            )

    def _log_occupancy_map(self, occupancy: InfoMap) -> None:
        """The scenario's map, once, static: its boundary as segments (``world/map/surface``) over its occupied cells
        filled (``world/map/occupied``: an image of the grid, rebuilt from the boundary, placed by a transform), both
        beneath the robots. A map whose data do not hold together is not drawn, and the event log says why."""
        try:
            packed = unpack_f32(occupancy.segments_f32, "map.segments_f32")
        except ProtocolError as exc:
            self._map_problems.append(f"the map is not drawn: {exc}")
            return
        if len(packed) % 4:
            self._map_problems.append(f"the map is not drawn: {len(packed)} numbers are not whole segments (4 each)")
            return
        segments = packed.reshape(-1, 2, 2).astype(np.float32)
        self.rec.log(
            entities.MAP_SURFACE,
            rr.LineStrips2D(
                segments, radii=[MAP_SURFACE_LINE], colors=[entities.Colour.MAP_SURFACE], draw_order=MAP_SURFACE_ORDER
            ),
            static=True,
        )
        width, height = (int(n) for n in occupancy.size)
        if width * height == 0:
            return
        if width > MAX_SIDE or height > MAX_SIDE:  # no world loads such a map: the info is wrong, not the map big
            self._map_problems.append(
                f"the map's grid of {width} x {height} cells is not filled in: its boundary only is drawn"
            )
            return
        try:
            occupied = occupied_cells(packed.reshape(-1, 2, 2), occupancy.origin, occupancy.resolution, occupancy.size)
        except ValueError as exc:
            self._map_problems.append(f"the map's occupied cells are not filled in ({exc}): its boundary only is drawn")
            return
        step = -(-max(width, height) // MAP_IMAGE_SIDE)  # cells per pixel side
        if step > 1:  # a pixel is occupied if any of its cells is: thin walls stay walls
            padded = np.zeros((-(-height // step) * step, -(-width // step) * step), dtype=bool)
            padded[:height, :width] = occupied
            occupied = padded.reshape(padded.shape[0] // step, step, padded.shape[1] // step, step).any(axis=(1, 3))
        pixels = np.zeros((*occupied.shape, 4), dtype=np.uint8)  # free cells stay transparent
        pixels[occupied] = entities.Colour.MAP_FILL
        # image pixel (u, v) spans [u, u+1] x [v, v+1]: row v of the array is the grid's row v from the bottom
        side = step * float(occupancy.resolution)
        origin = [float(occupancy.origin[0]), float(occupancy.origin[1]), 0.0]
        self.rec.log(entities.MAP_OCCUPIED, rr.Transform3D(translation=origin, scale=[side, side, 1.0]), static=True)
        self.rec.log(
            entities.MAP_OCCUPIED,
            rr.Image(pixels, color_model="RGBA", opacity=MAP_FILL_OPACITY, draw_order=MAP_FILL_ORDER),
            static=True,
        )

    # -- per tick ----------------------------------------------------------------------------------------------------

    def log_state(self, state: State) -> None:
        add = self.buffer.add
        tick = int(state.tick)
        if state.obstacles:
            n = len(state.obstacles)
            add(
                entities.OBSTACLES,
                rr.Ellipses2D,
                tick,
                n,
                centers=[o.position for o in state.obstacles],
                half_sizes=[(o.radius, o.radius) for o in state.obstacles],
                colors=np.array(
                    [
                        entities.Colour.OBSTACLE_DETECTED if o.detected_by else entities.Colour.OBSTACLE
                        for o in state.obstacles
                    ],
                    dtype=np.uint8,
                ),
            )
        if state.shapes:
            self._shapes(tick, state.shapes)
        if state.targets:
            ids = [t.id for t in state.targets]
            if self.targets.add(ids):
                self._log_target_styles()
            where = self.targets.spread(ids, [t.position for t in state.targets])
            add(entities.TARGETS, rr.Points2D, tick, len(where), positions=where)
        if state.robots:
            self._robots(tick, state.robots)
        self._trails(tick, state)
        for row_tick, row in self.planning.ready(tick):
            self._planning_row(row_tick, row)
        events = [e for e in state.events if e.kind != EventKind.HOLD]
        if events:
            self._time(tick)
            for event in events:
                template = EVENT_TEXT.get(event.kind, "{kind}: {robot} {other}")
                text = template.format(robot=event.robot, other=event.other, detail=event.detail, kind=event.kind)
                self._text(text, EVENT_LEVEL.get(event.kind, "DEBUG"))

    def _robots(self, tick: int, robots: Sequence[RobotState]) -> None:
        """Every robot's disc, sensor range, heading and metrics of this tick, one row per batch, in instance order
        (a robot missing from the state: NaN, drawn nowhere)."""
        add = self.buffer.add
        ids = [r.id for r in robots]
        new = [r for r in robots if r.id not in self.radius]
        if new:  # robots the world's info did not list: sized from the state, styled once more with the others
            self.radius.update((r.id, float(r.radius)) for r in new)
            self.robots.add([r.id for r in new])
            self._log_robot_styles()
        n = len(self.robots.ids)
        where = self.robots.spread(ids, [r.position for r in robots])
        add(entities.BODIES, rr.Ellipses2D, tick, n, centers=where)
        add(entities.SENSORS, rr.Ellipses2D, tick, n, centers=where)
        for name, values in (
            ("distance_to_target", [r.target_distance for r in robots]),
            ("clearance", [r.clearance for r in robots]),
        ):
            numbers = np.array([np.nan if v is None else v for v in values], dtype=np.float64)
            add(entities.metric(name), rr.Scalars, tick, n, scalars=self.robots.spread(ids, numbers, np.float64))
        turned = [r for r in robots if r.heading is not UNSET]
        if turned:
            slots = self.robots.slots([r.id for r in turned])
            headings = np.array([r.heading for r in turned], dtype=np.float32)
            length = self._heading_length[slots]
            vectors = np.stack([length * np.cos(headings), length * np.sin(headings)], 1)
            origins = np.array([r.position for r in turned], dtype=np.float32)
            add(
                entities.HEADINGS,
                rr.Arrows2D,
                tick,
                len(turned),
                origins=origins,
                vectors=vectors,
                class_ids=slots.astype(np.uint16),
            )
        scanned = [r for r in robots if r.scan_f32 is not UNSET]
        if scanned:
            self._scans(tick, scanned)

    def _scans(self, tick: int, robots: Sequence[RobotState]) -> None:
        """This tick's lidar returns as one row of points, each with its robot's class id (beams with no return are
        not drawn; a row with no point when nothing returned, so an older tick's points never stay on screen).
        Every robot's ranges are decoded, checked and placed in one numpy pass: per robot, numpy's call overhead on
        360 numbers would cost more than the numbers. A scan that does not fit the run's info is not drawn; the
        event log says so once per robot."""
        decoded: list[RobotState] = []  # robots whose ranges are in packed, in order
        packed: list[bytes] = []
        for robot in robots:
            angles = self._beam_angles.get(robot.id)
            if angles is None:
                self._skip_scan(tick, robot.id, "the run's info gives it no lidar beam layout")
            elif robot.heading is UNSET:
                self._skip_scan(tick, robot.id, "the state gives no heading to lay its beams from")
            else:
                try:
                    data = binascii.a2b_base64(robot.scan_f32, strict_mode=True)
                except ValueError:  # binascii.Error
                    self._skip_scan(tick, robot.id, "scan_f32 is not valid base64")
                    continue
                if len(data) % 4:
                    self._skip_scan(tick, robot.id, f"{len(data)} bytes are not whole float32 ranges")
                elif len(data) != 4 * len(angles):
                    self._skip_scan(tick, robot.id, f"{len(data) // 4} ranges for its {len(angles)} beams")
                elif len(angles):
                    decoded.append(robot)
                    packed.append(data)
        if not decoded:
            self.buffer.add(
                entities.SCANS, rr.Points2D, tick, 0, positions=np.zeros((0, 2), np.float32), class_ids=_NO_CLASSES
            )
            return
        layout = self._scan_layout(tuple(robot.id for robot in decoded))
        ranges = np.frombuffer(b"".join(packed), dtype="<f4")
        # a reading is a distance within the range, or +inf (no return): NaN, negatives and readings beyond the
        # range are not (float32 throughout: rerun draws float32, and numpy's float32 cos is twice as fast)
        returned = (ranges >= 0) & (ranges <= layout.reach)
        broken = np.zeros(len(decoded), dtype=bool)
        bad = ~returned & (ranges != np.inf)
        if bad.any():
            broken[layout.owner[bad]] = True
        hit = np.flatnonzero(returned)
        owner = layout.owner[hit]
        if broken.any():
            keep = ~broken[owner]
            hit, owner = hit[keep], owner[keep]
            for robot in (robot for robot, is_broken in zip(decoded, broken.tolist()) if is_broken):
                reach = self._sensor_range[robot.id]
                self._skip_scan(tick, robot.id, f"a reading neither within its range of {reach:g} m nor +inf")
        headings = np.array([robot.heading for robot in decoded], dtype=np.float32)
        centres = np.array([robot.position for robot in decoded], dtype=np.float32)
        towards = layout.angles[hit] + headings[owner]
        reach = ranges[hit]
        returns = np.empty((len(hit), 2), dtype=np.float32)
        np.multiply(reach, np.cos(towards), out=returns[:, 0])
        np.multiply(reach, np.sin(towards), out=returns[:, 1])
        returns += centres[owner]
        classes = layout.classes[owner]
        self.buffer.add(entities.SCANS, rr.Points2D, tick, len(hit), positions=returns, class_ids=classes)

    def _scan_layout(self, robots: tuple[str, ...]) -> _ScanLayout:
        """The beams of these robots' scans laid end to end (the same robots every tick, so built once)."""
        layout = self._scan_layouts.get(robots)
        if layout is None:
            beams = [len(self._beam_angles[rid]) for rid in robots]
            reach = [self._sensor_range[rid] * (1 + SCAN_RANGE_SLACK) for rid in robots]
            layout = self._scan_layouts[robots] = _ScanLayout(
                owner=np.repeat(np.arange(len(robots)), beams),
                angles=np.concatenate([self._beam_angles[rid] for rid in robots]).astype(np.float32),
                reach=np.repeat(np.array(reach, dtype=np.float32), beams),
                classes=self.robots.slots(robots).astype(np.uint16),
            )
        return layout

    def _skip_scan(self, tick: int, rid: str, problem: str) -> None:
        """No points for this robot at this tick; the problem is said once per robot."""
        if rid not in self._scan_warned:
            self._scan_warned.add(rid)
            self._time(tick)
            self._text(f"a scan of {rid} is not drawn: {problem} (further ones are skipped silently)", "WARN")

    def _shapes(self, tick: int, shapes: Sequence[ShapeState]) -> None:
        """Boxes, polygons and walls as line strips as thick as the wall (closed ones joined up). Those that never
        move are drawn once, static, and only their colour (detected or not) is logged per tick."""
        still = [s for s in shapes if s.id not in self._moving_shapes]
        moving = [s for s in shapes if s.id in self._moving_shapes]
        for entity, group in ((entities.SHAPES_STATIC, still), (entities.SHAPES_MOVING, moving)):
            if not group:
                continue
            colours = np.array(
                [entities.Colour.OBSTACLE_DETECTED if s.detected_by else entities.Colour.OBSTACLE for s in group],
                dtype=np.uint8,
            )
            if entity.endswith("moving") or entity not in self._styled:
                strips = [list(s.points) + ([s.points[0]] if s.closed else []) for s in group]
                radii = [max(s.thickness / 2, SHAPE_LINE) for s in group]
                labels = [s.id for s in group]
                if entity.endswith("static"):
                    self._style(
                        entity,
                        lambda strips=strips, radii=radii, labels=labels: rr.LineStrips2D(
                            strips, radii=radii, labels=labels
                        ),
                    )
                else:
                    self._time(tick)
                    self.rec.log(entity, rr.LineStrips2D(strips, radii=radii, labels=labels, colors=colours))
                    continue
            self.buffer.add(entity, rr.LineStrips2D, tick, len(group), colors=colours)

    def _trails(self, tick: int, state: State) -> None:
        """One segment per body: from where it was at the previous state to where it is (a point at the first).
        The top view draws every row up to the time cursor (a visible time range in the blueprint), so each path
        is its moves; segments of one length convert in one numpy pass (a path per row was 24 times slower)."""
        bodies = [(f"robot:{r.id}", r.position, self._colour(r.id)) for r in state.robots]
        bodies += [(f"target:{t.id}", t.position, entities.Colour.TARGET) for t in state.targets]
        if not bodies:
            return
        segments = np.array([(self._last.get(name, here), here) for name, here, _ in bodies], dtype=np.float32)
        colours = np.array([colour for _, _, colour in bodies], dtype=np.uint8)
        self._last.update((name, here) for name, here, _ in bodies)
        self.buffer.add(entities.TRAILS, rr.LineStrips2D, tick, len(bodies), strips=segments, colors=colours)

    def _text(self, text: str, level: str) -> None:
        self.rec.log(entities.EVENTS, rr.TextLog(text, level=level))

    def log_debug(self, debug: DebugData) -> None:
        rid, tick = debug.robot, debug.tick
        if self.robots.add([rid]):  # planning data of a robot neither the info nor a state has shown: sized later
            self._log_robot_styles()
        self.planning.add(self.robots.slot[rid], debug)
        if debug.trapped:
            self._time(tick)
            self._text(f"{rid} trapped: hills raised (trap escape)", "WARN")
        if debug.map is not None and rid in self.mapped:
            self._time(tick)
            self._log_map(rid, debug.position, debug.map)

    def _planning_row(self, tick: int, row: dict[int, DebugData]) -> None:
        """One tick's planning data of every robot that sent some: their populations and waypoints (class id: whose)
        and their plan times (NaN for the robots that sent none)."""
        slots = sorted(row)
        data = [row[k] for k in slots]
        sizes = [len(d.population) for d in data]
        populations = np.concatenate([np.asarray(d.population, dtype=np.float32).reshape(-1, 2) for d in data])
        owners = np.repeat(np.array(slots, dtype=np.uint16), sizes)
        add = self.buffer.add
        add(entities.POPULATIONS, rr.Points2D, tick, len(populations), positions=populations, class_ids=owners)
        waypoints = np.array([d.waypoint for d in data], dtype=np.float32)
        add(entities.WAYPOINTS, rr.Points2D, tick, len(data), positions=waypoints, class_ids=np.array(slots, np.uint16))
        plan_ms = np.full(len(self.robots.ids), np.nan)
        plan_ms[slots] = [d.plan_ms for d in data]
        add(entities.metric("plan_ms"), rr.Scalars, tick, len(plan_ms), scalars=plan_ms)

    def _log_map(self, rid: str, position: Sequence[float], surface) -> None:
        """The map drawn around the robot (x, y relative to it; its place in the view's grid is a static transform)
        with heights scaled to the grid's half width, so the
        3-D view's eye sees all of it whatever the fitness values; colours run from the lowest (blue) to the
        highest (red) value of this map."""
        n = surface.cells
        values = np.asarray(surface.values, dtype=np.float32).reshape(n, n)
        low, high = float(values.min()), float(values.max())
        shade = (values - low) / (high - low + 1e-9)
        x0, y0 = surface.origin[0] - position[0], surface.origin[1] - position[1]
        axis = np.arange(n, dtype=np.float32) * np.float32(surface.cell)
        gx, gy = np.meshgrid(x0 + axis, y0 + axis, indexing="xy")
        heights = shade * np.float32(self.map_half_width)
        vertices = np.stack([gx.ravel(), gy.ravel(), heights.ravel()], axis=1).astype(np.float32)
        flat = shade.ravel()
        colours = np.stack([60 + 195 * flat, 90 + 60 * (1 - flat), 200 * (1 - flat), np.full_like(flat, 255)], axis=1)
        if rid not in self._mesh_cells:  # the grid's triangles are the same every time: static, once per size
            self._mesh_cells[rid] = n
            self.rec.log(
                entities.imaginary_map(rid), rr.Mesh3D.from_fields(triangle_indices=_triangles(n)), static=True
            )
        elif self._mesh_cells[rid] != n:  # static triangles of another size would tear the mesh: said once, skipped
            if rid not in self._mesh_warned:
                self._mesh_warned.add(rid)
                self._text(
                    f"{rid} changed its map grid from {self._mesh_cells[rid]} to {n} cells a side: "
                    "maps of that size are not drawn",
                    "WARN",
                )
            return
        self.rec.log(
            entities.imaginary_map(rid),
            rr.Mesh3D.from_fields(vertex_positions=vertices, vertex_colors=colours.astype(np.uint8)),
        )
        i = int(np.clip(round(-y0 / surface.cell), 0, n - 1))
        j = int(np.clip(round(-x0 / surface.cell), 0, n - 1))
        self.rec.log(
            entities.imaginary_map(rid),  # the robot on its map: one entity path a map, not two
            rr.Points3D([[0.0, 0.0, heights[i, j]]], radii=[0.15], colors=[(0, 0, 0, 255)], labels=[rid]),
        )

    # -- what else happened ------------------------------------------------------------------------------------------

    def log_error(self, error: Error) -> None:
        if error.tick is not None:
            self._time(int(error.tick))
        level = "WARN" if error.severity == "warning" else "ERROR"
        self._text(f"rejected input from {error.robot}: {error.reason}", level)

    def log_gap(self, first: int, last: int) -> None:
        self._time(first)
        ticks = f"tick {first}" if first == last else f"ticks {first}-{last}"
        self._text(f"recorder missed the state of {ticks} ({GAP_CAUSE})", "WARN")

    def log_rejected(self, key: str, reason: str) -> None:
        self._text(f"recorder skipped a bad message on {key}: {reason}", "WARN")

    def log_end(self, status: Status) -> None:
        self._time(int(status.tick))
        self._text(f"run ended: {status.outcome} at tick {status.tick}", "INFO")

    def flush(self) -> None:
        self.buffer.send(self.rec, self.dt)
        self.file.flush()

    def close(self) -> None:
        for tick, row in self.planning.rest():  # the run is over: no robot's data of these ticks is still on its way
            self._planning_row(tick, row)
        self.buffer.send(self.rec, self.dt)
        self.file.close()
