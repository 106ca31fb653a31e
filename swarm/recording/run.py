"""A run's recording, logged from its protocol messages: ``info`` once, then ``state`` and the robots' planning
data as they come. Per-tick rows are buffered and sent in columns (``send_columns``) at each flush, so recording
costs little CPU next to the robots it records."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import rerun as rr

from swarm import defaults
from swarm.core.kinds import EventKind
from swarm.protocol import Error, Info, ShapeState, State, Status
from swarm.protocol.convert import DebugData
from swarm.recording.blueprint import TRAILS, run_blueprint
from swarm.recording.stream import RecordingFile

__all__ = ["TRAILS", "RunRecorder", "warm_up"]

OBSTACLE = (110, 110, 120, 255)
OBSTACLE_DETECTED = (220, 50, 47, 255)
TARGET = (240, 190, 20, 255)
SENSOR = (90, 160, 230, 255)
SHAPE_LINE = 0.04  # metres: how thick a polygon's outline is drawn
POPULATION = (160, 160, 160, 255)
WAYPOINT = (20, 200, 90, 255)
PALETTE = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (23, 190, 207),
    (188, 189, 34),
]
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
    run_blueprint(["r"], None, defaults.MAP_HALF_WIDTH)


def _colour(k: int) -> tuple[int, int, int, int]:
    return (*PALETTE[k % len(PALETTE)], 255)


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


def _triangles(n: int) -> np.ndarray:
    if n not in _TRIANGLES:
        i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
        a = (i * n + j).ravel()
        triangles = np.concatenate([np.stack([a, a + 1, a + n], 1), np.stack([a + 1, a + n + 1, a + n], 1)])
        _TRIANGLES[n] = triangles.astype(np.uint32)
    return _TRIANGLES[n]


class RunRecorder:
    def __init__(
        self,
        path: str,
        info: Info,
        *,
        viewer_port: int | None = None,
        map_robot: str | None = None,
        map_half_width: float = defaults.MAP_HALF_WIDTH,
    ):
        robots = [r.id for r in info.robots]
        self.info = info
        self.map_half_width = map_half_width
        blueprint = run_blueprint(robots, map_robot, map_half_width)
        self.file = RecordingFile(path, "swarm", info.run_id, blueprint, viewer_port=viewer_port)
        self.rec = self.file.rec
        self.colours = {rid: _colour(k) for k, rid in enumerate(robots)}
        self.radius = {r.id: float(r.radius) for r in info.robots}
        self._last: dict[str, tuple[float, float]] = {}  # robot or target -> where it was at the last state
        self.dt = float(info.dt)
        self.buffer = _ColumnBuffer()
        self._styled: set[str] = set()
        self._mesh_cells: dict[str, int] = {}  # robot -> the grid size its static triangles are for
        self._mesh_warned: set[str] = set()
        self._moving_shapes = {shape.id for shape in (info.shapes or ()) if shape.moving}
        self._log_static()

    @property
    def viewer_error(self) -> str | None:
        return self.file.viewer_error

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
            "world/bounds",
            rr.Boxes2D(
                centers=[[(xmin + xmax) / 2, (ymin + ymax) / 2]],
                half_sizes=[[(xmax - xmin) / 2, (ymax - ymin) / 2]],
                colors=[(80, 80, 80, 255)],
            ),
            static=True,
        )
        self.rec.log(TRAILS, rr.LineStrips2D.from_fields(radii=[0.05]), static=True)
        if self.info.obstacles:
            labels = [o.id for o in self.info.obstacles]
            self.rec.log("world/obstacles", rr.Ellipses2D.from_fields(labels=labels, line_radii=[0.05]), static=True)
        for robot in self.info.robots:
            rid, colour = robot.id, self.colours[robot.id]
            for metric, name in (
                ("distance_to_target", "distance to target (m)"),
                ("clearance", "clearance (m)"),
                ("plan_ms", "plan time (ms)"),
            ):
                self.rec.log(
                    f"metrics/{metric}/{rid}", rr.SeriesLines(colors=[colour], names=[f"{rid} {name}"]), static=True
                )
            radius, reach = robot.radius, robot.sensor_range
            self.rec.log(
                f"world/robots/{rid}/body",
                rr.Ellipses2D.from_fields(
                    colors=[colour], labels=[rid], line_radii=[0.06], half_sizes=[(radius, radius)]
                ),
                static=True,
            )
            self.rec.log(
                f"world/robots/{rid}/sensor",
                rr.Ellipses2D.from_fields(colors=[SENSOR], line_radii=[0.02], half_sizes=[(reach, reach)]),
                static=True,
            )
            self.rec.log(
                f"world/robots/{rid}/population",
                rr.Points2D.from_fields(radii=[0.03], colors=[POPULATION]),
                static=True,
            )
            self.rec.log(
                f"world/robots/{rid}/waypoint", rr.Points2D.from_fields(radii=[0.08], colors=[WAYPOINT]), static=True
            )
        # At tick 0, not static: a static event log would hide every later event.
        self._time(0)
        self._text(
            f"run {self.info.run_id}: scenario {self.info.scenario}, {len(self.colours)} robot(s), "
            f"seed {self.info.seed}",
            "INFO",
        )

    # -- per tick ----------------------------------------------------------------------------------------------------

    def log_state(self, state: State) -> None:
        add = self.buffer.add
        tick = int(state.tick)
        if state.obstacles:
            n = len(state.obstacles)
            add(
                "world/obstacles",
                rr.Ellipses2D,
                tick,
                n,
                centers=[o.position for o in state.obstacles],
                half_sizes=[(o.radius, o.radius) for o in state.obstacles],
                colors=np.array(
                    [OBSTACLE_DETECTED if o.detected_by else OBSTACLE for o in state.obstacles], dtype=np.uint8
                ),
            )
        if state.shapes:
            self._shapes(tick, state.shapes)
        for t in state.targets:
            entity = f"world/targets/{t.id}"
            self._style(entity, lambda t=t: rr.Points2D.from_fields(radii=[0.4], colors=[TARGET], labels=[t.id]))
            add(entity, rr.Points2D, tick, 1, positions=[t.position])
        for r in state.robots:
            rid, here = r.id, [r.position]
            if rid not in self.radius:  # a robot the world's info did not list: sized from the state, once
                self.radius[rid] = float(r.radius)
                self._style(
                    f"world/robots/{rid}/body",
                    lambda r=r: rr.Ellipses2D.from_fields(
                        half_sizes=[(r.radius,) * 2], line_radii=[0.06], labels=[r.id]
                    ),
                )
            add(f"world/robots/{rid}/body", rr.Ellipses2D, tick, 1, centers=here)
            add(f"world/robots/{rid}/sensor", rr.Ellipses2D, tick, 1, centers=here)
            if r.target_distance is not None:
                add(f"metrics/distance_to_target/{rid}", rr.Scalars, tick, 1, scalars=[r.target_distance])
            if r.clearance is not None:
                add(f"metrics/clearance/{rid}", rr.Scalars, tick, 1, scalars=[r.clearance])
        self._trails(tick, state)
        events = [e for e in state.events if e.kind != EventKind.HOLD]
        if events:
            self._time(tick)
            for event in events:
                template = EVENT_TEXT.get(event.kind, "{kind}: {robot} {other}")
                text = template.format(robot=event.robot, other=event.other, detail=event.detail, kind=event.kind)
                self._text(text, EVENT_LEVEL.get(event.kind, "DEBUG"))

    def _shapes(self, tick: int, shapes: Sequence[ShapeState]) -> None:
        """Boxes, polygons and walls as line strips as thick as the wall (closed ones joined up). Those that never
        move are drawn once, static, and only their colour (detected or not) is logged per tick."""
        still = [s for s in shapes if s.id not in self._moving_shapes]
        moving = [s for s in shapes if s.id in self._moving_shapes]
        for entity, group in (("world/shapes/static", still), ("world/shapes/moving", moving)):
            if not group:
                continue
            colours = np.array([OBSTACLE_DETECTED if s.detected_by else OBSTACLE for s in group], dtype=np.uint8)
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
        bodies = [(f"robot:{r.id}", r.position, self.colours.get(r.id, SENSOR)) for r in state.robots]
        bodies += [(f"target:{t.id}", t.position, TARGET) for t in state.targets]
        if not bodies:
            return
        segments = np.array([(self._last.get(name, here), here) for name, here, _ in bodies], dtype=np.float32)
        colours = np.array([colour for _, _, colour in bodies], dtype=np.uint8)
        self._last.update((name, here) for name, here, _ in bodies)
        self.buffer.add(TRAILS, rr.LineStrips2D, tick, len(bodies), strips=segments, colors=colours)

    def _text(self, text: str, level: str) -> None:
        self.rec.log("events", rr.TextLog(text, level=level))

    def log_debug(self, debug: DebugData) -> None:
        add = self.buffer.add
        rid, tick = debug.robot, debug.tick
        if len(debug.population):
            add(f"world/robots/{rid}/population", rr.Points2D, tick, len(debug.population), positions=debug.population)
        add(f"world/robots/{rid}/waypoint", rr.Points2D, tick, 1, positions=[debug.waypoint])
        add(f"metrics/plan_ms/{rid}", rr.Scalars, tick, 1, scalars=[debug.plan_ms])
        if debug.trapped:
            self._time(tick)
            self._text(f"{rid} trapped: hills raised (trap escape)", "WARN")
        if debug.map is not None:
            self._time(tick)
            self._log_map(rid, debug.position, debug.map)

    def _log_map(self, rid: str, position: Sequence[float], surface) -> None:
        """The map drawn around the robot (x, y relative to it) with heights scaled to the grid's half width, so the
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
            self.rec.log(f"map/{rid}", rr.Mesh3D.from_fields(triangle_indices=_triangles(n)), static=True)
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
            f"map/{rid}", rr.Mesh3D.from_fields(vertex_positions=vertices, vertex_colors=colours.astype(np.uint8))
        )
        i = int(np.clip(round(-y0 / surface.cell), 0, n - 1))
        j = int(np.clip(round(-x0 / surface.cell), 0, n - 1))
        self.rec.log(
            f"map/{rid}/robot", rr.Points3D([[0.0, 0.0, heights[i, j]]], radii=[0.15], colors=[(0, 0, 0, 255)])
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
        self._text(f"recorder missed the state of {ticks} (dropped on the way under load)", "WARN")

    def log_rejected(self, key: str, reason: str) -> None:
        self._text(f"recorder skipped a bad message on {key}: {reason}", "WARN")

    def log_end(self, status: Status) -> None:
        self._time(int(status.tick))
        self._text(f"run ended: {status.outcome} at tick {status.tick}", "INFO")

    def flush(self) -> None:
        self.buffer.send(self.rec, self.dt)
        self.file.flush()

    def close(self) -> None:
        self.buffer.send(self.rec, self.dt)
        self.file.close()
