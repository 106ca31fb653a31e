"""Ground truth and its stepping: pure, deterministic, no I/O.

One tick: every active robot moves to its commanded waypoint (clipped to its moving step and the bounds; no
command means it holds), then obstacles and targets move to their positions at the new time, then collisions,
clearances, catches and detections are evaluated on the new state. The world process (Zenoh) and the in-process
bench both drive this class, which is why their trajectories are identical.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from swarm.contracts import Observation, Scan, VelocityCommand
from swarm.core.contacts import PeerPairs, disc_gaps, peer_pairs, shape_surface, swept_still_shapes
from swarm.core.crowd import Crowd, CrowdMotion, CrowdSpec
from swarm.core.kinds import EventKind, Outcome, RobotStatus
from swarm.core.kinematics import DriveState, advance, holonomic_heading, toward_waypoint
from swarm.core.scenario import Scenario
from swarm.core.seeding import robot_rng
from swarm.core.sensing import lidar_scans, map_nearest, sensed_map_segments, within_view
from swarm.core.shapes import ShapeSet
from swarm.core.views import Rows, Views
from swarm.geometry.outline import Outline, closest_points
from swarm.geometry.raycast import beam_layout, segments_of
from swarm.geometry.sweep import swept_shape_distances
from swarm.ids import MAP_ID

__all__ = ["Event", "RobotStats", "World"]


_CHUNK = 512  # ticks of obstacle/target motion sampled at once


@dataclass(frozen=True)
class Event:
    tick: int
    kind: EventKind
    robot: str
    other: str = ""
    detail: str = ""


DISCOMFORT = 0.2  # metres: a move closer than this to a body is uncomfortable (CrowdNav's discomfort distance)


@dataclass
class RobotStats:
    steps: int = 0  # ticks in which the robot was active and moved (or held)
    path_length: float = 0.0
    collisions_obstacle: int = 0
    collisions_robot: int = 0
    min_clearance: float = float("inf")  # surface to surface, to obstacles and robots, over the run
    min_clearance_obstacle: float = float("inf")
    min_clearance_robot: float = float("inf")
    missed_ticks: int = 0
    discomfort_ticks: int = 0  # ticks whose move came closer than DISCOMFORT to a body (CrowdNav's "danger")
    caught: bool = False
    catch_tick: int | None = None
    detected: set[str] = field(default_factory=set)
    status: RobotStatus = RobotStatus.ACTIVE


class World:
    def __init__(self, scenario: Scenario):
        self.scenario = scenario
        self.robot_ids = tuple(r.id for r in scenario.robots)
        self.obstacle_ids = tuple(o.id for o in scenario.obstacles)
        self.target_ids = tuple(t.id for t in scenario.targets)
        self.robot_radii = np.array([r.radius for r in scenario.robots], dtype=float)
        self.sensor_ranges = np.array([r.sensor_range for r in scenario.robots], dtype=float)
        self.moving_steps = np.array([r.moving_step for r in scenario.robots], dtype=float)
        self.max_speeds = np.array(
            [
                r.kinematics.max_speed if r.kinematics.max_speed is not None else r.moving_step / scenario.dt
                for r in scenario.robots
            ],
            dtype=float,
        )
        self._steering = np.array([r.kinematics.kind != "holonomic" for r in scenario.robots], dtype=bool)
        self._fov_limited = np.array([not r.sensor.full_circle for r in scenario.robots], dtype=bool)
        self._half_fov = np.array([r.sensor.fov / 2 for r in scenario.robots], dtype=float)
        self._sensors = tuple(r.sensor for r in scenario.robots)
        self._lidar = np.array([r.sensor.is_lidar for r in scenario.robots], dtype=bool)
        self.map = scenario.map
        self.catch_radii = np.array([scenario.catch_radius_of(r) for r in scenario.robots], dtype=float)
        self.obstacle_radii = np.array([o.radius for o in scenario.obstacles], dtype=float)
        self.shapes = ShapeSet(scenario.shapes)
        self.shape_ids = tuple(self.shapes.ids)
        # discs first, then shapes: the columns of every (robots, obstacles) array below
        self.body_ids = self.obstacle_ids + self.shape_ids + ((MAP_ID,) if self.map is not None else ())
        self._shape_starts = np.array([s.motion.position(0.0) for s in scenario.shapes], dtype=float).reshape(-1, 2)
        self.robot_target = np.array(
            [self.target_ids.index(r.target) if r.target is not None else -1 for r in scenario.robots], dtype=int
        )
        self._index = {rid: i for i, rid in enumerate(self.robot_ids)}
        # obstacles that walk with the crowd: stepped each tick from the run's state (swarm.core.crowd)
        self._crowd_members = np.array(
            [k for k, o in enumerate(scenario.obstacles) if isinstance(o.motion, CrowdMotion)], dtype=np.int64
        )
        self.reset()

    # -- state -------------------------------------------------------------------------------------------------

    def reset(self) -> None:
        self.tick = 0
        self.robot_positions = np.array([r.start for r in self.scenario.robots], dtype=float).reshape(-1, 2)
        self.robot_headings = np.array([r.heading for r in self.scenario.robots], dtype=float)
        self._drives = [
            DriveState(float(x), float(y), float(h), 0.0, 0.0, 0.0)
            for (x, y), h in zip(self.robot_positions.tolist(), self.robot_headings.tolist())
        ]
        # the world's own random streams, apart from the planners': actuation noise and lidar noise
        seed = self.scenario.seed
        self._actuation_rngs = [robot_rng(seed, f"{r.id}/actuation") for r in self.scenario.robots]
        self._lidar_rngs = [robot_rng(seed, f"{r.id}/lidar") for r in self.scenario.robots]
        self.scans: dict[int, np.ndarray] = {}  # robot index -> its lidar's ranges (float32) at this tick
        self.active = np.ones(len(self.robot_ids), dtype=bool)
        self.target_caught = np.zeros(len(self.target_ids), dtype=bool)
        self.stats = {rid: RobotStats() for rid in self.robot_ids}
        self._stats = [self.stats[rid] for rid in self.robot_ids]  # in robot order
        self.events: list[Event] = []  # the last step's
        self._interim: list[Event] = []  # robots lost, absent or rejoined since the last step
        self._chunk_start = -1
        self._obstacle_chunk = np.zeros((0, len(self.obstacle_ids), 2))
        self._target_chunk = np.zeros((0, len(self.target_ids), 2))
        self._shape_chunk = np.zeros((0, len(self.shape_ids), 2))
        # targets whose motion depends on the run (they flee robots) are stepped here, not sampled
        self._stateful_targets = {
            k: np.array(t.motion.start, dtype=float) for k, t in enumerate(self.scenario.targets) if t.motion.stateful
        }
        self.crowd = self._start_crowd(seed)
        self._robots_before = self.robot_positions.copy()  # a tick ago: the robots' velocities, for the crowd
        self._obstacles_before = self._sample(0)[0]  # the disc obstacles a tick ago: their velocities, for sensing
        self._overlap_obstacle = np.zeros((len(self.robot_ids), len(self.body_ids)), dtype=bool)
        self._overlap_pairs = np.zeros(0, dtype=np.int64)  # i·n + j of the robot pairs (i, j) overlapping now
        self._known = np.zeros((len(self.robot_ids), len(self.body_ids)), dtype=bool)  # ever detected, per robot
        self._evaluate()

    def _start_crowd(self, seed: int) -> Crowd | None:
        if not len(self._crowd_members):
            return None
        obstacles = self.scenario.obstacles
        members = [(obstacles[k].radius, obstacles[k].motion) for k in self._crowd_members.tolist()]
        targets = _positions(self.scenario.targets, np.zeros(1))[0]
        goals = np.full((len(self.robot_ids), 2), np.nan)
        goals[self.robot_target >= 0] = targets[self.robot_target[self.robot_target >= 0]]
        spec = self.scenario.crowd or CrowdSpec()
        return Crowd(spec, members, self.robot_positions, goals, self.robot_radii, robot_rng(seed, "crowd"))

    @property
    def time(self) -> float:
        return self.tick * self.scenario.dt

    @property
    def obstacle_positions(self) -> np.ndarray:
        return self._sample(self.tick)[0]

    @property
    def robot_velocities(self) -> np.ndarray:
        """(robots, 2) m/s: each robot's move over the last tick / dt, as the world made it (zero at tick 0)."""
        return (self.robot_positions - self._robots_before) / self.scenario.dt

    @property
    def obstacle_velocities(self) -> np.ndarray:
        """(obstacles, 2) m/s: each disc obstacle's move over the last tick / dt (zero at tick 0 and when still)."""
        return (self.obstacle_positions - self._obstacles_before) / self.scenario.dt

    @property
    def target_positions(self) -> np.ndarray:
        return self._sample(self.tick)[1]

    @property
    def done(self) -> bool:
        return self.outcome is not None

    @property
    def outcome(self) -> Outcome | None:
        """``caught`` when the end rule is met, ``timeout`` at max_ticks, ``incomplete`` when no robot is left in the
        run (all finished or absent) but the end rule is not met. A lost robot keeps the run open: its agent may
        rejoin (the world process decides how long to wait for it)."""
        if self._end_rule_met():
            return Outcome.CAUGHT
        if self.tick >= self.scenario.max_ticks:
            return Outcome.TIMEOUT
        if not self.active.any() and not self.awaiting_rejoin:
            return Outcome.INCOMPLETE
        return None

    @property
    def awaiting_rejoin(self) -> bool:
        """Some robot is lost (its agent went away) and could still come back."""
        return any(s.status == RobotStatus.LOST for s in self.stats.values())

    @property
    def any_finished(self) -> bool:
        """Some robot's target was caught (by itself or a teammate)."""
        return any(s.status in (RobotStatus.CAUGHT, RobotStatus.DONE) for s in self.stats.values())

    def _end_rule_met(self) -> bool:
        if not len(self.target_ids):
            return False
        if self.scenario.end == "any":
            return bool(self.target_caught.any())
        return bool(self.target_caught.all())

    def index_of(self, robot_id: str) -> int:
        return self._index[robot_id]

    def _sample(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        start = tick - tick % _CHUNK
        if start != self._chunk_start:
            times = np.arange(start, start + _CHUNK, dtype=float) * self.scenario.dt
            self._obstacle_chunk = _positions(self.scenario.obstacles, times)
            self._target_chunk = _positions(self.scenario.targets, times)
            if self.shape_ids and self.shapes.moving:
                self._shape_chunk = _positions(self.scenario.shapes, times)
            self._chunk_start = start
        targets = self._target_chunk[tick - start]
        obstacles = self._obstacle_chunk[tick - start]
        if self.crowd is not None:
            obstacles = obstacles.copy()
            obstacles[self._crowd_members] = self.crowd.positions
        if self._stateful_targets:
            targets = targets.copy()
            for k, position in self._stateful_targets.items():
                targets[k] = position
        return obstacles, targets

    def shape_outline(self) -> tuple[Outline, list[np.ndarray]]:
        """Every shape as it is now: their outline and each one's vertices."""
        if not self.shape_ids:
            return Outline.of([], [], []), []
        if not self.shapes.moving:
            return self.shapes.at(self._shape_starts, 0.0)
        self._sample(self.tick)
        anchors = self._shape_chunk[self.tick - self._chunk_start]
        return self.shapes.at(anchors, self.time)

    # -- sensing -----------------------------------------------------------------------------------------------

    def observe(self, robot_id: str) -> Observation:
        """What robot ``robot_id`` senses now: with the disc sensor, bodies whose surface is within its sensor range
        of its centre (and field of view); with a lidar, its scan (and nothing else)."""
        return self.views().observation(self._index[robot_id])

    def views(self) -> Views:
        """What every robot senses now, computed once per tick for all of them (see :class:`Views`)."""
        if self._views is None:
            self._views = self._make_views()
        return self._views

    def _make_views(self) -> Views:
        obstacles, targets = self._sample(self.tick)
        n, m, j = len(self.robot_ids), len(self.obstacle_ids), len(self.shape_ids)
        has_target = self.robot_target >= 0
        if len(self.target_ids):
            has_target &= ~self.target_caught[np.maximum(self.robot_target, 0)]
        else:
            has_target[:] = False
        target_xy = np.full((n, 2), np.nan)
        target_xy[has_target] = targets[self.robot_target[has_target]]
        disc = ~self._lidar
        detected = self._detected_obstacles & disc[:, None]
        peers = self._peers
        seen = peers.seen & disc[peers.i]
        vertices = self.shape_outline()[1] if j and detected[:, m : m + j].any() else []
        if self.map is not None:
            sensing = np.flatnonzero(detected[:, m + j]).tolist()
            pieces = [self._sensed_map(i) for i in sensing]
            rows = np.repeat(np.array(sensing, dtype=np.int64), [len(p) for p in pieces])
            map_pieces = Rows.of(rows, np.concatenate(pieces) if pieces else np.zeros(0, np.int64), n)
            map_segments = self.map.segments
        else:
            map_pieces, map_segments = Rows.of_mask(np.zeros((n, 0), dtype=bool)), np.zeros((0, 2, 2))
        specs = self.scenario.shapes
        return Views(
            tick=self.tick,
            time=self.time,
            robot_ids=self.robot_ids,
            positions=self.robot_positions.copy(),
            headings=self.robot_headings.copy(),
            velocities=self.robot_velocities,
            radii=self.robot_radii,
            targets=target_xy,
            has_target=has_target,
            obstacle_ids=self.obstacle_ids,
            obstacle_positions=obstacles,
            obstacle_velocities=(obstacles - self._obstacles_before) / self.scenario.dt,
            obstacle_radii=self.obstacle_radii,
            obstacles=Rows.of_mask(detected[:, :m]),
            peers=Rows.of(peers.i[seen], peers.j[seen], n),
            shape_ids=self.shape_ids,
            shape_vertices=vertices,
            shape_closed=tuple(spec.closed for spec in specs),
            shape_thickness=tuple(spec.thickness for spec in specs),
            shapes=Rows.of_mask(detected[:, m : m + j]),
            map_segments=map_segments,
            map_pieces=map_pieces,
            scans={i: self.scan_of(i) for i in self.scans},
            lidar=self._lidar,
        )

    def _sensed_map(self, i: int) -> np.ndarray:
        """The indices (increasing) of the map's surface segments within robot i's range (and view)."""
        view = (self.robot_headings[i], self._half_fov[i]) if self._fov_limited[i] else None
        return sensed_map_segments(self.map, self.robot_positions[i], float(self.sensor_ranges[i]), view)

    # -- stepping ----------------------------------------------------------------------------------------------

    def step(self, commands: Mapping[str, np.ndarray | VelocityCommand | None]) -> list[Event]:
        """Advance one tick. ``commands`` maps robot id → waypoint (2,), a :class:`VelocityCommand`, or None (hold).
        Returns this tick's events."""
        if self.done:
            raise RuntimeError(f"the run is over ({self.outcome}); reset() to start again")
        self.events, self._interim = self._interim, []
        previous = self.robot_positions.copy()
        before = self._bodies_now()
        holds: list[tuple[int, str]] = []
        jumps: list[int] = []  # holonomic robots given a waypoint: they move together, in _jump
        waypoints: list = []  # arrays or pairs of numbers
        steered: list[tuple[int, np.ndarray | VelocityCommand]] = []
        for i in np.flatnonzero(self.active).tolist():
            self._stats[i].steps += 1
            command = commands.get(self.robot_ids[i])
            if command is None:
                holds.append((i, "no command"))
            elif isinstance(command, VelocityCommand):
                if math.isfinite(command.v) and math.isfinite(command.omega):
                    steered.append((i, command))
                else:
                    holds.append((i, "non-finite velocity"))
            else:
                jumps.append(i)
                waypoints.append(command)
        if jumps:
            where, targets = np.array(jumps), np.array(waypoints, dtype=float).reshape(-1, 2)
            move = targets - previous[where]
            finite = np.isfinite(np.hypot(move[:, 0], move[:, 1]))
            holds += [(i, "non-finite waypoint") for i in where[~finite].tolist()]
            steering = self._steering[where]
            steered += [(jumps[k], targets[k]) for k in np.flatnonzero(finite & steering).tolist()]
            moving = finite & ~steering
            self._jump(where[moving], targets[moving], previous)
        for i, command in steered:
            self._drive(i, command)
            self._stats[i].path_length += float(np.hypot(*(self.robot_positions[i] - previous[i])))
        holds.sort()
        for i, problem in holds:
            self._stats[i].missed_ticks += 1
            self.events.append(Event(self.tick + 1, EventKind.HOLD, self.robot_ids[i], detail=problem))
            if self._steering[i]:
                self._drive(i, VelocityCommand(0.0, 0.0))  # a moving robot brakes within its limits
        for k, position in self._stateful_targets.items():
            if not self.target_caught[k]:
                motion = self.scenario.targets[k].motion
                self._stateful_targets[k] = motion.step(
                    position, self.robot_positions, self.scenario.dt, self.scenario.bounds
                )
        if self.crowd is not None:  # from the robots where they were: everybody moves at once
            velocities = (previous - self._robots_before) / self.scenario.dt
            self.crowd.step(previous, velocities, self.robot_radii, self.scenario.dt)
        self._robots_before = previous
        self._obstacles_before = before[0]
        self.tick += 1
        self._evaluate((previous, *before))
        return self.events

    def _jump(self, robots: np.ndarray, waypoints: np.ndarray, previous: np.ndarray) -> None:
        """Today's (the paper's) holonomic move of these robots: straight to each one's waypoint, clipped to its
        moving step and the bounds."""
        if not len(robots):
            return
        here = previous[robots]
        move = waypoints - here
        length = np.hypot(move[:, 0], move[:, 1])
        steps = self.moving_steps[robots]
        far = length > steps
        move[far] *= (steps[far] / length[far])[:, None]
        xmin, ymin, xmax, ymax = self.scenario.bounds
        r = self.robot_radii[robots]
        target = np.clip(here + move, np.stack([xmin + r, ymin + r], axis=1), np.stack([xmax - r, ymax - r], axis=1))
        moved = target - here
        self.robot_positions[robots] = target
        headings = self.robot_headings
        for i, dx, dy, length in zip(
            robots.tolist(), moved[:, 0].tolist(), moved[:, 1].tolist(), np.hypot(moved[:, 0], moved[:, 1]).tolist()
        ):
            headings[i] = holonomic_heading(float(headings[i]), dx, dy)
            self._stats[i].path_length += length

    def _drive(self, i: int, command: np.ndarray | VelocityCommand) -> None:
        """A move by the robot's kinematics: a velocity command as given, a waypoint through the controller."""
        spec = self.scenario.robots[i].kinematics
        x, y = self.robot_positions[i].tolist()
        state = self._drives[i]
        state = DriveState(x, y, float(self.robot_headings[i]), state.v, state.omega, state.steering)
        dt, top = self.scenario.dt, float(self.max_speeds[i])
        if isinstance(command, VelocityCommand):
            v, omega = command.v, command.omega
        else:
            v, omega = toward_waypoint(spec, state, float(command[0]), float(command[1]), dt, top)
        moved = advance(spec, state, v, omega, dt, top, self._actuation_rngs[i])
        target = self._inside(i, np.array([moved.x, moved.y]))
        if target[0] != moved.x or target[1] != moved.y:
            moved = DriveState(float(target[0]), float(target[1]), moved.heading, 0.0, moved.omega, moved.steering)
        self._drives[i] = moved
        self.robot_headings[i] = moved.heading
        self.robot_positions[i] = target

    def _inside(self, i: int, point: np.ndarray) -> np.ndarray:
        xmin, ymin, xmax, ymax = self.scenario.bounds
        r = self.robot_radii[i]
        return np.clip(point, [xmin + r, ymin + r], [xmax - r, ymax - r])

    def remove_robot(self, robot_id: str, status: RobotStatus = RobotStatus.LOST) -> None:
        """Take a robot out of the run (its process died); its body stays where it was as an obstacle."""
        i = self._index[robot_id]
        status = RobotStatus(status)
        if self.active[i]:
            self.active[i] = False
            self.stats[robot_id].status = status
            self._interim.append(Event(self.tick, EventKind(status), robot_id))

    def rejoin_robot(self, robot_id: str) -> None:
        """A lost robot's agent came back: the robot continues from where its body is now."""
        i = self._index[robot_id]
        stats = self.stats[robot_id]
        if not self.active[i] and stats.status in (RobotStatus.LOST, RobotStatus.ABSENT) and not self.done:
            self.active[i] = True
            stats.status = RobotStatus.ACTIVE
            self._interim.append(Event(self.tick, EventKind.REJOIN, robot_id))

    def take_interim_events(self) -> list[Event]:
        """Events since the last step (lost, absent, rejoined robots), for a state published before the next step;
        they are then not repeated in the next step's events."""
        events, self._interim = self._interim, []
        return events

    def detected_obstacle_mask(self) -> np.ndarray:
        """(robots, bodies) bool: which active robot senses which obstacle now (the columns of ``body_ids``: discs,
        then shapes)."""
        return self._detected_obstacles & self.active[:, None]

    def _limit_to_view(self, obstacles: np.ndarray, peers: PeerPairs) -> None:
        """Robots whose sensor has a field of view detect only bodies whose nearest point lies within it (a disc's:
        toward its centre)."""
        fov = np.flatnonzero(self._fov_limited)
        here, heading, half = self.robot_positions[fov], self.robot_headings[fov], self._half_fov[fov]
        nearest = [np.broadcast_to(obstacles, (len(fov), *obstacles.shape))]  # one point per body, as body_ids
        if self.shape_ids:
            nearest.append(closest_points(here[:, 0], here[:, 1], self.shape_outline()[0]).transpose(1, 0, 2))
        if self.map is not None:
            nearest.append(np.stack([map_nearest(self.map, h, float(self.sensor_ranges.max())) for h in here]))
        points = np.concatenate(nearest, axis=1)
        self._detected_obstacles[fov] &= within_view(here[:, None], heading[:, None], half[:, None], points)
        ask = np.flatnonzero(peers.seen & self._fov_limited[peers.i])
        observer, seen = peers.i[ask], self.robot_positions[peers.j[ask]]
        looking = self.robot_positions[observer], self.robot_headings[observer], self._half_fov[observer]
        peers.seen[ask] = within_view(*looking, seen)

    def _scan(
        self, robots: list[int], obstacles: np.ndarray, shape_segments: tuple | None = None
    ) -> dict[int, np.ndarray]:
        """The lidar readings now of every robot of a list of indices (a dict, index -> readings, in that order):
        every beam against the discs, the other robots, the shapes (their edges as :func:`segments_of` gives them,
        computed once per tick by the caller) and the map."""
        discs = np.vstack([obstacles, self.robot_positions]), np.concatenate([self.obstacle_radii, self.robot_radii])
        origins, edges, thickness = [np.zeros((0, 2))], [np.zeros((0, 2))], [np.zeros(0)]
        if self.shape_ids:
            a, e, h = shape_segments if shape_segments is not None else segments_of(self.shape_outline()[0])
            origins.append(a), edges.append(e), thickness.append(h)
        if self.map is not None:
            surface = self.map.segments
            origins.append(surface[:, 0]), edges.append(surface[:, 1] - surface[:, 0])
            thickness.append(np.zeros(len(surface)))
        segments = np.vstack(origins), np.vstack(edges), np.concatenate(thickness)
        return lidar_scans(
            robots, self.robot_positions, self.robot_headings, self._sensors, self.sensor_ranges, self._lidar_rngs,
            discs, len(obstacles), segments,
        )  # fmt: skip

    def scan_of(self, i: int) -> Scan | None:
        """Robot i's scan at this tick (None: not a lidar robot, or not active)."""
        ranges = self.scans.get(i)
        if ranges is None:
            return None
        sensor = self.scenario.robots[i].sensor
        angle_min, increment = beam_layout(sensor.beams, sensor.fov)
        return Scan(angle_min, increment, float(self.sensor_ranges[i]), ranges)

    def _bodies_now(self) -> tuple[np.ndarray, np.ndarray]:
        """Where the disc obstacles and the shapes' anchors are at this tick (for the next step's sweep)."""
        obstacles = self._sample(self.tick)[0]
        if self.shape_ids and self.shapes.moving:
            return obstacles, self._shape_chunk[self.tick - self._chunk_start]
        return obstacles, self._shape_starts

    def _swept_obstacle_gaps(
        self,
        before: tuple[np.ndarray, np.ndarray, np.ndarray],
        swept_obstacle: np.ndarray,
        surface_now: np.ndarray,
        moved: np.ndarray,
    ) -> np.ndarray:
        """The smallest gaps (robots, bodies) during the last tick, every body moving straight from where it was to
        where it is: the disc obstacles' ``swept_obstacle``, then the shapes' and the map's (``surface_now``: each
        robot's signed distance to each shape now, (robots, shapes))."""
        robots_then, _, anchors_then = before
        robots, radii = self.robot_positions, self.robot_radii
        if self.shape_ids:
            outline, _ = self.shape_outline()
            anchors = self._bodies_now()[1]
            if self.shapes.moving:
                # each path in the shape's own frame (its turning within the tick is neglected)
                swept_shapes = np.vstack(
                    [
                        swept_shape_distances(robots_then + (anchors[j] - anchors_then[j]), robots, outline.select([j]))
                        for j in range(len(self.shape_ids))
                    ]
                )
            else:
                swept_shapes = swept_still_shapes(robots_then, robots, radii, outline, surface_now, moved)
            swept_obstacle = np.hstack([swept_obstacle, swept_shapes.T - radii[:, None]])
        if self.map is not None:
            along = self.map.swept_distance(robots_then, robots) - radii
            swept_obstacle = np.hstack([swept_obstacle, along[:, None]])
        return swept_obstacle

    def _evaluate(self, before: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> None:
        """Collisions, clearances, catches and detections on the current state; ``before`` (robots, obstacles and
        shape anchors at the previous tick) makes contacts and minimum clearances count along the tick's moves."""
        self._views = None
        obstacles, targets = self._sample(self.tick)
        robots = self.robot_positions
        n = len(self.robot_ids)
        moved = np.zeros(n) if before is None else np.hypot(*(robots - before[0]).T)  # each robot's move this tick
        gap_obstacle, swept_discs = disc_gaps(
            robots, self.robot_radii, self.sensor_ranges, obstacles, self.obstacle_radii,
            None if before is None else before[:2], moved,
        )  # fmt: skip
        surface = np.zeros((n, 0))
        if self.shape_ids:
            outline, _ = self.shape_outline()
            surface = shape_surface(
                robots, self.robot_radii, self.sensor_ranges, outline, moved
            )  # (n, shapes), centre to surface
            gap_obstacle = np.hstack([gap_obstacle, surface - self.robot_radii[:, None]])
        if self.map is not None:
            gap_obstacle = np.hstack([gap_obstacle, (self.map.distance_at(robots) - self.robot_radii)[:, None]])
        swept_obstacle = (
            gap_obstacle if before is None else self._swept_obstacle_gaps(before, swept_discs, surface, moved)
        )
        peers = self._peers = peer_pairs(
            robots, self.robot_radii, self.sensor_ranges, None if before is None else before[0], moved
        )

        # Per-robot clearance now (surface to surface, any body) and distance to its target, for recorders.
        nearest = np.full(n, np.inf)
        if gap_obstacle.shape[1]:
            nearest = np.minimum(nearest, gap_obstacle.min(axis=1))
        if n > 1:
            nearest = np.minimum(nearest, peers.row_min(peers.gap))
        self.clearance_now = nearest
        has_target = self.robot_target >= 0
        self.target_distance_now = np.full(n, np.nan)
        if has_target.any() and len(self.target_ids):
            t = targets[self.robot_target[has_target]]
            self.target_distance_now[has_target] = np.hypot(*(robots[has_target] - t).T)

        # Detection: the body's surface lies within sensor range of the robot's centre (and its field of view).
        self._detected_obstacles = gap_obstacle + self.robot_radii[:, None] <= self.sensor_ranges[:, None]
        if self._fov_limited.any():
            self._limit_to_view(obstacles, peers)
        lidars = np.flatnonzero(self._lidar & self.active).tolist()
        shape_segments = segments_of(self.shape_outline()[0]) if lidars and self.shape_ids else None
        self.scans = self._scan(lidars, obstacles, shape_segments)

        # a contact starts when a pair that did not overlap at the last tick overlaps at any moment of this one
        fresh = self._detected_obstacles & self.active[:, None] & ~self._known
        self._known |= fresh
        new_obstacle = (swept_obstacle < 0.0) & ~self._overlap_obstacle
        new_robot = (peers.swept < 0.0) & ~np.isin(peers.codes, self._overlap_pairs)
        self._overlap_obstacle = gap_obstacle < 0.0
        self._overlap_pairs = peers.codes[peers.gap < 0.0]
        self._count_contacts(fresh, new_obstacle, swept_obstacle, new_robot, peers)
        if gap_obstacle.shape[1]:
            obstacle_min = swept_obstacle.min(axis=1).tolist()
            for stats, value in zip(self._stats, obstacle_min):
                stats.min_clearance_obstacle = min(stats.min_clearance_obstacle, value)
        if n > 1:
            for stats, value in zip(self._stats, peers.row_min(peers.swept).tolist()):
                stats.min_clearance_robot = min(stats.min_clearance_robot, value)
        for stats in self._stats:
            stats.min_clearance = min(stats.min_clearance_obstacle, stats.min_clearance_robot)
        if before is not None:
            closest = np.full(n, np.inf)
            if gap_obstacle.shape[1]:
                closest = np.minimum(closest, swept_obstacle.min(axis=1))
            if n > 1:
                closest = np.minimum(closest, peers.row_min(peers.swept))
            for i in np.flatnonzero(self.active & (closest < DISCOMFORT)).tolist():
                self._stats[i].discomfort_ticks += 1

        aimed = self.active & has_target
        if len(self.target_ids):
            aimed &= ~self.target_caught[np.maximum(self.robot_target, 0)]
        for i in np.flatnonzero(aimed & (self.target_distance_now <= self.catch_radii)).tolist():
            t = self.robot_target[i]
            if self.target_caught[t]:
                continue  # a teammate earlier in the order caught it this tick
            self.target_caught[t] = True
            stats = self._stats[i]
            stats.caught, stats.catch_tick, stats.status = True, self.tick, RobotStatus.CAUGHT
            self.events.append(Event(self.tick, EventKind.CATCH, self.robot_ids[i], self.target_ids[t]))
        # Robots whose target is caught (by themselves or a teammate) are done and stop.
        if len(self.target_ids):
            for i in np.flatnonzero(self.active & has_target & self.target_caught[np.maximum(self.robot_target, 0)]):
                self.active[i] = False
                if self._stats[i].status == RobotStatus.ACTIVE:
                    self._stats[i].status = RobotStatus.DONE
        if self._end_rule_met():
            self.active[:] = False

    def _count_contacts(
        self,
        fresh: np.ndarray,
        new_obstacle: np.ndarray,
        swept_obstacle: np.ndarray,
        new_robot: np.ndarray,
        peers: PeerPairs,
    ) -> None:
        """The events of new detections and contacts, robot by robot in order (each robot's detections, then its
        contacts with bodies, then with robots), and the contacts' counts."""
        detections: dict[int, list[int]] = {}
        for i, k in zip(*(a.tolist() for a in np.nonzero(fresh))):
            detections.setdefault(i, []).append(k)
        contacts: dict[int, list[int]] = {}
        for i, k in zip(*(a.tolist() for a in np.nonzero(new_obstacle))):
            contacts.setdefault(i, []).append(k)
        touches: dict[int, list[int]] = {}
        for i, k in zip(peers.i[new_robot].tolist(), peers.j[new_robot].tolist()):
            touches.setdefault(i, []).append(k)
        for i in sorted(detections.keys() | contacts.keys() | touches.keys()):
            robot_id, stats = self.robot_ids[i], self._stats[i]
            for k in detections.get(i, ()):
                if self.body_ids[k] not in stats.detected:
                    stats.detected.add(self.body_ids[k])
                    self.events.append(Event(self.tick, EventKind.DETECT, robot_id, self.body_ids[k]))
            for k in contacts.get(i, ()):
                stats.collisions_obstacle += 1
                depth = f"depth {-swept_obstacle[i, k]:.3f} m"
                self.events.append(Event(self.tick, EventKind.COLLISION, robot_id, self.body_ids[k], depth))
            for k in touches.get(i, ()):
                stats.collisions_robot += 1
                if i < k:  # one event per pair
                    depth = f"depth {-peers.swept_of(i, k):.3f} m"
                    self.events.append(
                        Event(self.tick, EventKind.COLLISION, robot_id, "robot:" + self.robot_ids[k], depth)
                    )


def _positions(bodies, times: np.ndarray) -> np.ndarray:
    if not bodies:
        return np.zeros((times.size, 0, 2))
    return np.stack([b.motion.positions(times) for b in bodies], axis=1)
