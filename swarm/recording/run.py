"""What the project records, from plain run data (protocol messages, bench records). The core never imports
rerun and agents never load it (~0.7 s and ~80 MB per process, measured). A run is written through
swarm.recording.rerun_arrow (rerun_bindings + pyarrow, ~0.1 s to load); a bench, which runs for minutes anyway, through
the rerun SDK (its bar chart is a tensor, not worth encoding by hand).

Entity tree (mirrors the scene):

    /world/bounds                      static box of the world's bounds
    /world/obstacles                   all obstacles; red while any robot detects one (as in the paper's Fig. 5)
    /world/targets/<id>                target, with /trail/<k>
    /world/robots/<id>/body            disc of the robot's radius; /sensor its sensor range; /trail/<k> its path
    /world/robots/<id>/population      the final SOMA population of its plan; /waypoint the chosen point
    /map/<id>                          the robot's own imaginary map (Mesh3D, every k ticks) and /robot on it
    /metrics/{distance_to_target,clearance,plan_ms}/<id>   time series, one plot per quantity
    /events                            text log: detection, collision, trap escape, catch, robot lost
    /bench/trajectories, /bench/steps  a bench: every run's path overlaid (Fig. 7) and steps per run (Fig. 8)

Timelines: ``tick`` (sequence) and ``sim_time`` (duration, seconds).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["TRAIL_PIECE", "RunRecorder", "record_bench"]

# A path is logged in pieces of this many ticks, /trail/0, /trail/1, …: each tick's row holds only the piece being
# drawn, and the viewer shows every earlier piece at its last row. One row per tick holding the whole path made
# the data grow with the square of the run (a 1000-tick, 5-robot file was 6.7 MB, mostly trails).
TRAIL_PIECE = 64

OBSTACLE = (110, 110, 120, 255)
OBSTACLE_DETECTED = (220, 50, 47, 255)
TARGET = (240, 190, 20, 255)
SENSOR = (90, 160, 230, 255)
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


def _colour(k: int) -> tuple[int, int, int, int]:
    return (*PALETTE[k % len(PALETTE)], 255)


def layout(robots: Sequence[str], map_robot: str | None = None):
    """The viewer's layout: the 2-D world on the left; on the right the imaginary map of ``map_robot`` (default:
    the first robot), one tab per time series (their scales differ: metres to the target, centimetres of clearance,
    milliseconds of planning), and the events."""
    from swarm.recording.rerun_arrow import Container, View

    series = Container(
        "tabs",
        [
            View("TimeSeries", "/metrics/distance_to_target", "Distance to target (m)"),
            View("TimeSeries", "/metrics/clearance", "Clearance (m)"),
            View("TimeSeries", "/metrics/plan_ms", "Plan time (ms)"),
        ],
    )
    right = [series, View("TextLog", "/events", "Events")]
    shown = map_robot if map_robot is not None else (robots[0] if robots else None)
    if shown is not None:
        right.insert(0, View("3D", f"/map/{shown}", f"Imaginary map of {shown}"))
    return Container(
        "horizontal", [View("2D", "/world", "World (top view)"), Container("vertical", right)], column_shares=[3, 2]
    )


class _ColumnBuffer:
    """Rows waiting to be sent with ``send_columns``: ~0.5 µs a row, against ~100 µs for one ``log`` call."""

    def __init__(self):
        self.rows: dict[str, dict[str, Any]] = {}

    def add(self, entity: str, archetype, tick: int, count: int, **fields) -> None:
        """One row of ``count`` instances; each field ``count`` items: a list of plain values, or an array whose
        first axis is the instances (kept whole and joined once at send: a SOMA population is 40 points a row)."""
        entry = self.rows.get(entity)
        if entry is None:
            entry = self.rows[entity] = {
                "archetype": archetype,
                "ticks": [],
                "lengths": [],
                "fields": {k: [] for k in fields},
                "arrays": {k for k, v in fields.items() if isinstance(v, np.ndarray)},
            }
        entry["ticks"].append(tick)
        entry["lengths"].append(count)
        arrays = entry["arrays"]
        for name, value in fields.items():
            if name in arrays:
                entry["fields"][name].append(value)
            else:
                entry["fields"][name].extend(value)

    def send(self, rec, dt: float) -> None:
        for entity, entry in self.rows.items():
            if entry["ticks"]:
                fields = {
                    name: np.concatenate(values) if name in entry["arrays"] else values
                    for name, values in entry["fields"].items()
                }
                rec.send_columns(entity, entry["archetype"], entry["ticks"], dt, entry["lengths"], **fields)
                entry["ticks"], entry["lengths"] = [], []
                entry["fields"] = {k: [] for k in entry["fields"]}


class RunRecorder:
    """Logs one run from its protocol messages (``info`` once, then ``state`` and ``debug`` as they come).

    Per-tick data is buffered and sent in columns at each :meth:`flush` (the recorder process flushes every
    second and at the end), so recording costs little CPU next to the robots it records.
    """

    def __init__(
        self,
        path: str,
        info: dict[str, Any],
        *,
        recording_id: str | None = None,
        viewer_port: int | None = None,
        map_robot: str | None = None,
    ):
        from swarm.recording.rerun_arrow import Recording

        self.info = info
        self.rec = Recording("swarm", recording_id or info.get("run_id"))
        robots = [r["id"] for r in info["robots"]]
        self.colours = {rid: _colour(k) for k, rid in enumerate(robots)}
        self.radius = {r["id"]: float(r["radius"]) for r in info["robots"]}
        self.sensor = {r["id"]: float(r["sensor_range"]) for r in info["robots"]}
        self.trails: dict[str, _Trail] = {rid: _Trail() for rid in robots}
        self.target_trails: dict[str, _Trail] = {t["id"]: _Trail() for t in info["targets"]}
        self.dt = float(info["dt"])
        self.buffer = _ColumnBuffer()
        self._styled: set[str] = set()
        self._mesh_cells: dict[str, int] = {}  # robot -> the grid size its static triangles are for
        self._mesh_warned: set[str] = set()
        self.rec.open(path, layout(robots, map_robot), viewer_port=viewer_port)
        self._log_static()

    def _time(self, tick: int) -> None:
        self.rec.set_time(tick, self.dt)

    def _style(self, entity: str, make_archetype) -> None:
        """Constant properties (colour, radius, label) once, static, instead of on every row."""
        if entity not in self._styled:
            self._styled.add(entity)
            archetype, fields = make_archetype()
            self.rec.log(entity, archetype, static=True, **fields)

    def _log_static(self) -> None:
        xmin, ymin, xmax, ymax = self.info["bounds"]
        self.rec.log(
            "world/bounds",
            "Boxes2D",
            static=True,
            centers=[[(xmin + xmax) / 2, (ymin + ymax) / 2]],
            half_sizes=[[(xmax - xmin) / 2, (ymax - ymin) / 2]],
            colors=[(80, 80, 80, 255)],
        )
        obstacles = self.info.get("obstacles", [])
        if obstacles:
            self.rec.log(
                "world/obstacles", "Ellipses2D", static=True, labels=[o["id"] for o in obstacles], line_radii=[0.05]
            )
        for rid, colour in self.colours.items():
            for metric, name in (
                ("distance_to_target", "distance to target (m)"),
                ("clearance", "clearance (m)"),
                ("plan_ms", "plan time (ms)"),
            ):
                self.rec.log(
                    f"metrics/{metric}/{rid}", "SeriesLines", static=True, colors=[colour], names=[f"{rid} {name}"]
                )
            # a robot's size and sensor range never change: static, so each tick's row is its centre alone
            radius, reach = self.radius[rid], self.sensor[rid]
            self.rec.log(
                f"world/robots/{rid}/body",
                "Ellipses2D",
                static=True,
                colors=[colour],
                labels=[rid],
                line_radii=[0.06],
                half_sizes=[(radius, radius)],
            )
            self.rec.log(
                f"world/robots/{rid}/sensor",
                "Ellipses2D",
                static=True,
                colors=[SENSOR],
                line_radii=[0.02],
                half_sizes=[(reach, reach)],
            )
            self.rec.log(f"world/robots/{rid}/population", "Points2D", static=True, radii=[0.03], colors=[POPULATION])
            self.rec.log(f"world/robots/{rid}/waypoint", "Points2D", static=True, radii=[0.08], colors=[WAYPOINT])
        # At tick 0, not static: static data of an entity shadows all of its timed data in rerun, and would
        # hide every later event.
        self._time(0)
        self._text(
            f"run {self.info.get('run_id')}: scenario {self.info.get('scenario')}, "
            f"{len(self.colours)} robot(s), seed {self.info.get('seed')}",
            "INFO",
        )

    def log_state(self, state: dict[str, Any]) -> None:
        add = self.buffer.add
        tick = int(state["tick"])
        obstacles = state["obstacles"]
        if obstacles:
            add(
                "world/obstacles",
                "Ellipses2D",
                tick,
                len(obstacles),
                centers=[o["position"] for o in obstacles],
                half_sizes=[(o["radius"], o["radius"]) for o in obstacles],
                colors=[OBSTACLE_DETECTED if o["detected_by"] else OBSTACLE for o in obstacles],
            )
        for t in state["targets"]:
            self._style(
                f"world/targets/{t['id']}",
                lambda t=t: ("Points2D", dict(radii=[0.4], colors=[TARGET], labels=[t["id"]])),
            )
            add(f"world/targets/{t['id']}", "Points2D", tick, 1, positions=[t["position"]])
            self._trail(
                f"world/targets/{t['id']}/trail",
                self.target_trails.setdefault(t["id"], _Trail()),
                tick,
                t["position"],
                TARGET,
                0.04,
            )
        for r in state["robots"]:
            rid = r["id"]
            here = [r["position"]]
            if rid not in self.radius:  # a robot the world's info did not list: sized from the state, once
                self.radius[rid] = float(r["radius"])
                self._style(
                    f"world/robots/{rid}/body",
                    lambda rid=rid: (
                        "Ellipses2D",
                        dict(half_sizes=[(self.radius[rid],) * 2], line_radii=[0.06], labels=[rid]),
                    ),
                )
            add(f"world/robots/{rid}/body", "Ellipses2D", tick, 1, centers=here)
            add(f"world/robots/{rid}/sensor", "Ellipses2D", tick, 1, centers=here)
            self._trail(
                f"world/robots/{rid}/trail",
                self.trails.setdefault(rid, _Trail()),
                tick,
                r["position"],
                self.colours.get(rid, SENSOR),
                0.05,
            )
            if r.get("target_distance") is not None:
                add(f"metrics/distance_to_target/{rid}", "Scalars", tick, 1, scalars=[r["target_distance"]])
            if r.get("clearance") is not None:
                add(f"metrics/clearance/{rid}", "Scalars", tick, 1, scalars=[r["clearance"]])
        events = [e for e in state.get("events", []) if e["kind"] != "hold"]
        if events:
            self._time(tick)
            for event in events:
                self._event(event)

    def _trail(self, entity: str, trail: _Trail, tick: int, point, colour, radius: float) -> None:
        piece = trail.append(point)
        path = f"{entity}/{trail.pieces - 1}"
        self._style(path, lambda: ("LineStrips2D", dict(colors=[colour], radii=[radius])))
        self.buffer.add(path, "LineStrips2D", tick, 1, strips=[piece])

    def _event(self, event: dict[str, Any]) -> None:
        kind, robot, other = event["kind"], event["robot"], event.get("other", "")
        text = {
            "detect": f"{robot} detected obstacle {other}",
            "collision": f"COLLISION: {robot} with {other} ({event.get('detail', '')})",
            "catch": f"{robot} caught target {other}",
            "lost": f"{robot} lost (its agent is gone)",
            "rejoin": f"{robot} rejoined",
            "absent": f"{robot} never joined",
        }.get(kind, f"{kind}: {robot} {other}")
        level = {"collision": "ERROR", "lost": "WARN", "absent": "WARN", "catch": "INFO"}.get(kind, "DEBUG")
        self._text(text, level)

    def _text(self, text: str, level: str) -> None:
        self.rec.log("events", "TextLog", text=[text], level=[level])

    def log_debug(self, debug: dict[str, Any]) -> None:
        add = self.buffer.add
        rid = debug["robot"]
        tick = int(debug["tick"])
        population = debug.get("population")
        if population is not None and len(population):
            add(f"world/robots/{rid}/population", "Points2D", tick, len(population), positions=population)
        add(f"world/robots/{rid}/waypoint", "Points2D", tick, 1, positions=[debug["waypoint"]])
        add(f"metrics/plan_ms/{rid}", "Scalars", tick, 1, scalars=[debug["plan_ms"]])
        if debug.get("trapped"):
            self._time(tick)
            self._text(f"{rid} trapped: hills raised (trap escape)", "WARN")
        surface = debug.get("map")
        if surface:
            self._time(tick)
            self._log_map(rid, debug["position"], surface)

    def _log_map(self, rid: str, position: Sequence[float], surface: dict[str, Any]) -> None:
        n = int(surface["cells"])
        values = np.asarray(surface["values"], dtype=np.float32).reshape(n, n)
        x0, y0 = surface["origin"]
        axis = np.arange(n, dtype=np.float32) * np.float32(surface["cell"])
        gx, gy = np.meshgrid(x0 + axis, y0 + axis, indexing="xy")
        vertices = np.stack([gx.ravel(), gy.ravel(), values.ravel()], axis=1)
        low, high = float(values.min()), float(values.max())
        shade = (values.ravel() - low) / (high - low + 1e-9)
        colours = np.stack(
            [60 + 195 * shade, 90 + 60 * (1 - shade), 200 * (1 - shade), np.full_like(shade, 255)], axis=1
        ).astype(np.uint8)
        if rid not in self._mesh_cells:  # the grid's triangles are the same every time: static, once per size
            self._mesh_cells[rid] = n
            self.rec.log(f"map/{rid}", "Mesh3D", static=True, triangle_indices=_triangles(n))
        elif self._mesh_cells[rid] != n:  # static triangles of another size would tear the mesh: said once, skipped
            if rid not in self._mesh_warned:
                self._mesh_warned.add(rid)
                self._text(
                    f"{rid} changed its map grid from {self._mesh_cells[rid]} to {n} cells a side: maps of "
                    "that size are not drawn",
                    "WARN",
                )
            return
        self.rec.log(f"map/{rid}", "Mesh3D", vertex_positions=vertices, vertex_colors=colours)
        here = np.array(position, dtype=np.float32)
        i = int(np.clip(round((here[1] - y0) / surface["cell"]), 0, n - 1))
        j = int(np.clip(round((here[0] - x0) / surface["cell"]), 0, n - 1))
        self.rec.log(
            f"map/{rid}/robot",
            "Points3D",
            positions=[[here[0], here[1], values[i, j]]],
            radii=[0.15],
            colors=[(0, 0, 0, 255)],
        )

    def log_error(self, error: dict[str, Any]) -> None:
        if error.get("tick") is not None:
            self._time(int(error["tick"]))
        level = "WARN" if error.get("severity") == "warning" else "ERROR"
        self._text(f"rejected input from {error.get('robot')}: {error.get('reason')}", level)

    def log_gap(self, first: int, last: int) -> None:
        self._time(first)
        ticks = f"tick {first}" if first == last else f"ticks {first}-{last}"
        self._text(f"recorder missed the state of {ticks} (dropped on the way under load)", "WARN")

    def log_rejected(self, key: str, reason: str) -> None:
        self._text(f"recorder skipped a bad message on {key}: {reason}", "WARN")

    def log_end(self, status: dict[str, Any]) -> None:
        self._time(int(status.get("tick", 0)))
        self._text(f"run ended: {status.get('outcome')} at tick {status.get('tick')}", "INFO")

    def flush(self) -> None:
        self.buffer.send(self.rec, self.dt)
        self.rec.flush()

    def close(self) -> None:
        self.buffer.send(self.rec, self.dt)
        self.rec.close()


class _Trail:
    """A path in pieces of TRAIL_PIECE moves; a piece starts where the previous one ends, so they join up."""

    def __init__(self):
        self._piece = np.zeros((TRAIL_PIECE + 1, 2), dtype=np.float32)
        self.count = 0
        self.pieces = 1  # the one being drawn is number pieces - 1

    def append(self, point) -> np.ndarray:
        """Add a point; the piece being drawn, with it (a copy)."""
        if self.count == TRAIL_PIECE + 1:  # full: the next piece starts at this one's last point
            self._piece[0] = self._piece[TRAIL_PIECE]
            self.count = 1
            self.pieces += 1
        self._piece[self.count] = point
        self.count += 1
        return self._piece[: self.count].copy()


_TRIANGLES: dict[int, np.ndarray] = {}


def _triangles(n: int) -> np.ndarray:
    if n not in _TRIANGLES:
        i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
        a = (i * n + j).ravel()
        _TRIANGLES[n] = np.concatenate([np.stack([a, a + 1, a + n], 1), np.stack([a + 1, a + n + 1, a + n], 1)]).astype(
            np.uint32
        )
    return _TRIANGLES[n]


def record_bench(
    path: str,
    summary: dict[str, Any],
    trajectories: dict[int, dict[str, np.ndarray]],
    bodies: dict[str, np.ndarray] | None = None,
) -> None:
    """The paper's Figs. 7 and 8 for a bench: every run's trajectories overlaid, and the steps of each run."""
    import rerun as rr
    import rerun.blueprint as rrb

    rec = rr.RecordingStream("swarm-bench", recording_id=f"bench-{summary['scenario']}-{summary['base_seed']}")
    rec.save(
        path,
        default_blueprint=rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial2DView(origin="/bench/trajectories", name="All runs (Fig. 7)"),
                rrb.BarChartView(origin="/bench/steps", name="Steps per run (Fig. 8)"),
            )
        ),
    )
    strips, colours = [], []
    for k, (_seed, paths) in enumerate(sorted(trajectories.items())):
        for path_xy in paths.values():
            strips.append(np.asarray(path_xy, dtype=np.float32))
            colours.append(_colour(k))
    if strips:
        rec.log("bench/trajectories/robots", rr.LineStrips2D(strips, colors=colours, radii=[0.03]), static=True)
    for name, path_xy in (bodies or {}).items():
        colour = TARGET if name.startswith("target") else OBSTACLE
        rec.log(
            f"bench/trajectories/{name.replace(' ', '_')}",
            rr.LineStrips2D([np.asarray(path_xy, dtype=np.float32)], colors=[colour], radii=[0.05], labels=[name]),
            static=True,
        )
    records = summary["per_run"]
    steps = np.array([r["steps"] if r["caught"] else 0 for r in records], dtype=np.float64)
    rec.log(
        "bench/steps",
        rr.BarChart(steps, abscissa=np.array([r["seed"] for r in records], dtype=np.float64)),
        static=True,
    )
    rec.log(
        "bench/summary",
        rr.TextLog(
            f"{summary['caught']}/{summary['runs']} caught, median steps {summary['steps']['median']}, "
            f"collisions {summary['collisions']}"
        ),
        static=True,
    )
    rec.flush()
    rec.disconnect()
