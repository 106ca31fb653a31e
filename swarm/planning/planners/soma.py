"""The paper's planner: descend the imaginary map (eq. 1) one moving step at a time with SOMA (eqs. 2-4).

Beyond the paper, for safety (documented in docs/method.md):
- hills sit at each detected body's *predicted* next position (velocity from the robot's own successive
  observations), not where it was seen;
- a hard clearance ``margin``: a candidate whose surface gap to a predicted body is below it pays a steep
  linear penalty, so SOMA picks a safe waypoint whenever one exists, and the least unsafe one otherwise;
- world bounds are a wall the waypoint may not cross;
- a hard last line between robots (``half_gap``): the chosen waypoint keeps to our half of the gap to every sensed
  peer (swarm/planning/safety.py), so robots that all obey it never touch.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from swarm.config import spec
from swarm.contracts import Observation, Plan, RobotBody
from swarm.geometry.outline import Outline, signed_distances
from swarm.planning.fitness import MapTerms, imaginary_map
from swarm.planning.perception import ScanMotion, scan_pieces, scan_shapes
from swarm.planning.planners.base import Planner, register_planner
from swarm.planning.safety import half_gap_waypoint
from swarm.planning.soma_search import SomaSettings, soma_map
from swarm.planning.tracking import (
    PieceMemory,
    PointTracker,
    ShapeMemory,
    SurfacePieces,
    Surroundings,
    SurroundingsMemory,
)

__all__ = ["SomaParams", "SomaPlanner", "warm_up"]


@dataclass(frozen=True)
class SomaParams:
    # Table 3 of the paper
    pop_size: int = spec(40, min=2, doc="SOMA PopSize")
    migrations: int = spec(10, min=1, max=1000, doc="SOMA Migration")
    path_length: float = spec(2.7, exclusive_min=0.0, max=100.0, doc="SOMA PathLength")
    prt: float = spec(0.1, exclusive_min=0.0, max=1.0, doc="SOMA PRT")
    step: float = spec(0.11, exclusive_min=0.0, doc="SOMA Step")
    # Eq. (1)
    alpha: float = spec(1.0, exclusive_min=0.0, doc="sunken coefficient of the target (per metre)")
    b: float = spec(2.0, exclusive_min=0.0, doc="influential coefficient of obstacles (m^2)")
    c: float = spec(1.0, min=0.0, doc="dynamic influential coefficient of obstacles")
    # Safety, beyond the paper
    margin: float = spec(0.1, min=0.0, doc="hard clearance kept to every predicted body surface (m)")
    penalty: float = spec(1000.0, min=0.0, doc="cost per metre of clearance below the margin")
    predict: bool = spec(True, doc="use bodies' estimated velocities (else: assume they stand still)")
    inertia: float = spec(0.1, min=0.0, doc="cost per metre of change from the previous move (commits to a side)")
    smooth_beyond: float = spec(
        1.5,
        min=0.0,
        doc="hills of bodies farther than this (gap, m) are evaluated to second order around the robot (exact "
        "Taylor); inf: all exact",
    )
    memory: int = spec(200, min=0, doc="ticks a detected obstacle stays on the map after it left sensor range")
    piece_length: float = spec(
        1.0,
        exclusive_min=0.0,
        doc="a shape's surface is on the map as straight pieces of at most this length (m), a hill each",
    )
    scan_tolerance: float = spec(
        0.05,
        exclusive_min=0.0,
        doc="a lidar's returns are joined into polylines straight to within this (m); raise it above the range noise",
    )
    scan_reserve: float = spec(
        2.0,
        min=0.0,
        doc="moving steps by which a lidar's surface may lie nearer than the scan shows by the next tick (one for "
        "its own move, robots outrunning obstacles as the paper assumes; one for the part of a body the beams did "
        "not see): its wall on the map is that much thicker on either side",
    )
    keep_right: float = spec(
        0.3,
        min=0.0,
        doc="lean to the right (cost per metre of leftward move) while a peer robot is close: the head-on tie-break",
    )
    peer_reserve: float = spec(
        1.0,
        min=0.0,
        doc="a peer may move this many of its observed or our own moving steps this tick; the guard keeps the "
        "margin beyond",
    )
    foresight: int = spec(
        0,
        min=0,
        max=100,
        doc="ticks ahead that a moving obstacle's path raises hills (at its position after 2, 3, ... ticks at its "
        "velocity; not guarded): the map slopes away from where it is going; 0 or 1: the next tick only",
    )
    foresight_weight: float = spec(1.0, min=0.0, doc="factor on c of those hills ahead")
    yield_weight: float = spec(
        0.1,
        exclusive_min=0.0,
        max=1.0,
        doc="with right_of_way: factor on the penalty for coming within reach of a peer we yield to while an "
        "obstacle or wall boxes us in (below 1: squeezed, give way to the peer rather than the obstacle); "
        "elsewhere that guard is full",
    )
    right_of_way: bool = spec(
        True,
        doc="peers yield by id when held up: a robot held up guards only the current bodies of peers with a "
        "greater id (they keep clear of its reach); off: every robot always keeps clear of every peer's reach",
    )
    held_progress: float = spec(
        0.8,
        min=0.0,
        max=1.0,
        doc="held up (for right_of_way) while the mean progress per tick toward the target over the trap "
        "window is below this fraction of the moving step",
    )
    half_gap: bool = spec(
        True,
        doc="hard last line between robots: the chosen waypoint is moved to the nearest point of our half of the gap "
        "to every sensed peer (docs/method.md); if every robot obeys it, none can touch; off: the soft guards only",
    )
    # Trap escape (Fig. 3)
    trap_window: int = spec(10, min=2, doc="ticks over which progress toward the target is judged")
    trap_progress: float = spec(
        0.05, min=0.0, max=1.0, doc="trapped when the mean progress per tick is below this fraction of the moving step"
    )
    trap_gain: float = spec(3.0, min=1.0, doc="factor applied to c of the surrounding obstacles when trapped")
    trap_max_gain: float = spec(100.0, min=1.0, doc="cap on the accumulated factor")
    trap_decay: float = spec(0.9, min=0.0, max=1.0, doc="per-tick decay of the factor once free again")
    trap_hold: int = spec(150, min=0, doc="ticks at most that raised hills stay up before they decay")
    trap_lean: float = spec(0.3, min=0.0, doc="lean to the right while escaping (cost per metre of leftward move)")

    @property
    def soma(self) -> SomaSettings:
        return SomaSettings(self.pop_size, self.migrations, self.path_length, self.prt, self.step)


@register_planner("soma")
class SomaPlanner(Planner):
    params_type = SomaParams
    params: SomaParams

    def __init__(self, body: RobotBody, params: SomaParams, rng: np.random.Generator):
        super().__init__(body, params, rng)
        self._settings = params.soma
        self._memory = SurroundingsMemory(body.dt, recall=params.memory)
        self._shape_memory = ShapeMemory(body.dt, recall=params.memory)
        self._pieces = PieceMemory(params.memory, params.piece_length)
        # a scan's surfaces move at most a robot's step per tick (robots outrun obstacles, paper Sect. 2.1)
        self._scan_motion = ScanMotion(2.0 * body.moving_step) if params.predict else None
        self._markers: list[tuple[int, float, float]] = []  # (tick, x, y) where the robot was trapped among shapes
        self._target = PointTracker(body.dt)
        self._trap = TrapMonitor(params, body.moving_step)
        self._last: tuple[int, np.ndarray] | None = None  # (tick, position) of the previous plan
        self._map_inputs: dict | None = None  # what the last plan's map was built from, for map_values()

    def plan(self, observation: Observation) -> Plan:
        body, params = self.body, self.params
        here = np.asarray(observation.position, dtype=float)
        if observation.target is None:
            return Plan(waypoint=here.copy())
        target = np.asarray(observation.target, dtype=float)
        tx, ty = float(target[0]), float(target[1])
        vx, vy = self._target.update(observation.tick, tx, ty)
        predicted_target = (tx + vx * body.dt, ty + vy * body.dt)

        known = self._memory.update(observation.tick, observation.obstacles, observation.peers)
        ids, positions, radii, still, is_peer = known.ids, known.positions, known.radii, known.still, known.is_peer
        predicted = positions + known.velocities * body.dt if params.predict else positions
        scanned = observation.scan is not None
        if scanned:  # a lidar robot: its scan's surfaces, this tick's only (nothing of a scan is remembered)
            reserve_width = 2.0 * params.scan_reserve * body.moving_step
            walls = scan_shapes(observation, params.scan_tolerance, reserve_width, self._scan_motion)
            outline, pieces = None, scan_pieces(walls, params.piece_length)
        else:
            shapes = self._shape_memory.update(observation.tick, observation.shapes, predict=params.predict)
            outline = shapes.outline() if len(shapes) else None
            pieces = self._pieces.update(observation.tick, shapes, here, body.sensor_range)
        piece_outline = None
        distance = math.hypot(tx - float(here[0]), ty - float(here[1]))
        still_ids = tuple(i for i, s in zip(ids, still) if s)
        if len(pieces):
            # a scan cannot tell still surfaces from moving ones: all of them count for the trap rule
            still_ids += tuple(i for i, s in zip(pieces.ids, pieces.still.tolist()) if s or scanned)
        trapped = self._trap.update(observation.tick, distance, still_ids)
        if len(pieces):
            piece_outline, piece_c = self._with_markers(observation.tick, here, trapped, pieces)
        else:
            piece_c = params.c
        reserve = weights = None
        if known.has_peers:
            reserve, weights = np.zeros(len(ids)), np.ones(len(ids))
            rows = known.peer_rows
            reserve[rows], weights[rows] = self._peer_guards(
                observation.robot_id, here, known, predicted, self._trap.held, outline
            )
            predicted = np.where(is_peer[:, None], positions, predicted)
        c = params.c * self._trap.gains(ids)
        centres, hill_radii, keeps_right = predicted, radii, is_peer
        if params.foresight > 1 and len(ids):
            centres, hill_radii, c, reserve, weights, keeps_right = self._paths_ahead(
                known, predicted, radii, c, reserve, weights, is_peer
            )

        terms = MapTerms.relative_to(
            here,
            target=predicted_target,
            centres=centres,
            radii=hill_radii,
            c=c,
            robot_radius=body.radius,
            alpha=params.alpha,
            b=params.b,
            margin=params.margin,
            penalty=params.penalty,
            bounds=body.bounds,
            reach=body.moving_step,
            inertia=params.inertia,
            keep_right=params.keep_right,
            reserve=reserve,
            guard_weights=weights,
            keeps_right=keeps_right,
            smooth_beyond=params.smooth_beyond,
            lean_right=params.trap_lean if self._trap.escaping else 0.0,
            last_move=self._last_move(observation.tick, here),
            shapes=None if scanned else outline,
            pieces=piece_outline,
            piece_c=piece_c,
            guard_pieces=scanned,
        )
        self._map_inputs = {
            "target": predicted_target,
            "centres": centres,
            "radii": hill_radii,
            "c": c,
            "shapes": piece_outline,
            "shape_heights": piece_c if piece_outline is not None else None,
        }
        result = soma_map(terms, body.moving_step, self._settings, self.rng)
        waypoint = here + np.array([result.best.real, result.best.imag])
        peers = observation.peers
        if params.half_gap and len(peers):
            waypoint, _ = half_gap_waypoint(
                here, waypoint, body.radius, body.moving_step, peers.positions, peers.radii, body.bounds
            )
        self._last = (observation.tick, here)
        population = here + result.population.view(result.population.real.dtype).reshape(-1, 2)
        return Plan(waypoint=waypoint, fitness=result.best_cost, population=population, trapped=trapped)

    def _paths_ahead(self, known, predicted, radii, c, reserve, weights, is_peer):
        """Hills where each moving obstacle will be 2 … foresight ticks ahead at its velocity, unguarded (the guard
        stays on the next tick's position): bodies, their radii, c, reserve, guard weights and keep-right flags."""
        params, dt = self.params, self.body.dt
        speed = np.hypot(known.velocities[:, 0], known.velocities[:, 1])
        moving = np.flatnonzero(~is_peer & (speed * dt > 1e-3))
        if not len(moving):
            return predicted, radii, c, reserve, weights, is_peer
        ahead = np.arange(2, params.foresight + 1, dtype=float)
        ghosts = known.positions[moving, None, :] + known.velocities[moving, None, :] * dt * ahead[None, :, None]
        count = len(moving) * len(ahead)
        n = len(radii)
        c = np.broadcast_to(np.asarray(c, dtype=float), (n,))
        reserve = np.zeros(n) if reserve is None else reserve
        weights = np.ones(n) if weights is None else weights
        return (
            np.vstack([predicted, ghosts.reshape(-1, 2)]),
            np.concatenate([radii, np.repeat(radii[moving], len(ahead))]),
            np.concatenate([c, np.repeat(c[moving], len(ahead)) * params.foresight_weight]),
            np.concatenate([reserve, np.zeros(count)]),
            np.concatenate([weights, np.zeros(count)]),
            np.concatenate([is_peer, np.zeros(count, dtype=bool)]),
        )

    def _with_markers(
        self, tick: int, here: np.ndarray, trapped: bool, pieces: SurfacePieces
    ) -> tuple[Outline, np.ndarray]:
        """Among shapes, a trap is filled from where the robot stands: each time it is trapped, a hill of height
        c·trap_gain is left at its position for trap_hold ticks (the pieces of a wall keep their c: raising them
        pushes the robot straight back from a long wall instead of along it; docs/method.md)."""
        params = self.params
        if trapped:
            self._markers.append((tick, float(here[0]), float(here[1])))
        self._markers = [m for m in self._markers if tick - m[0] <= params.trap_hold]
        c = np.full(len(pieces), params.c)
        if not self._markers:
            return pieces.outline(), c
        points = [np.array([[x, y]]) for _, x, y in self._markers]
        joined = Outline.of(
            [*pieces.segments, *points],
            [False] * (len(pieces) + len(points)),
            [*pieces.half_thickness, *([0.0] * len(points))],
        )
        return joined, np.concatenate([c, np.full(len(points), params.c * params.trap_gain)])

    def _peer_guards(
        self, robot_id: str, here: np.ndarray, known: Surroundings, predicted: np.ndarray, held: bool, shapes=None
    ) -> tuple[np.ndarray, np.ndarray]:
        """For each sensed peer: how far beyond its current body our waypoint keeps the margin, and the weight
        of that clearance's penalty.

        Peers are planning too, at the same moment: instead of guessing their move, guard their current position
        plus all the room they can move into this tick; if every robot does this, no two can touch. One side of
        each pair is enough for that, so with ``right_of_way`` a robot that is held up (less than
        ``held_progress`` of a step per tick toward its target over the trap window: e.g. a knot of robots around
        one target) stops reserving the reach of peers with a greater id — they still reserve its reach, whatever
        it does — and guards only their current bodies, unless one is boxed in (an obstacle or wall, as we know
        them, closer to it than two moving steps plus the margin) and could not yield.

        Our guard of the reach of a peer with a smaller id is soft (``yield_weight``) only while we are boxed in
        ourselves: squeezed between an obstacle and the peer, we give up room to the peer rather than to the
        obstacle, which keeps nothing, and the peer, seeing us boxed in by the same rule, keeps reserving our reach
        even when held up. Anywhere else a held-up peer guards only our current body, so our guard of its reach is
        all that keeps the two apart, and it is full: soft, a robot squeezed between peers gave that reach up to
        keep clear of a third robot, and the held-up peer moved into it.
        """
        body, params = self.body, self.params
        peers = known.peer_rows
        velocities = known.velocities[peers]
        speed = np.hypot(velocities[:, 0], velocities[:, 1]) * body.dt
        reach = params.peer_reserve * np.maximum(speed, body.moving_step)
        weights = np.ones(len(reach))
        if not params.right_of_way:
            return reach, weights
        prefix = len("robot:")
        greater = [pid[prefix:] > robot_id for pid in known.peer_ids()]
        yields = np.array(greater, dtype=bool)
        if False in greater and self._boxed_in_here(here, known, predicted, shapes):
            weights[~yields] = params.yield_weight
        if not (held and yields.any()):
            return reach, weights
        boxed = self._boxed_in(known.positions[peers], known.radii[peers], known, predicted, shapes)
        return np.where(yields & ~boxed, 0.0, reach), weights

    def _boxed_in_here(self, here: np.ndarray, known: Surroundings, predicted: np.ndarray, shapes=None) -> bool:
        """:meth:`_boxed_in` for our own body, the bounds first and in scalars: asked on every plan among peers,
        it decides there in an open arena without the dozen array calls of the general case."""
        body = self.body
        if body.bounds is not None:
            xmin, ymin, xmax, ymax = body.bounds
            x, y = float(here[0]), float(here[1])
            walls = min(x - xmin, y - ymin, xmax - x, ymax - y) - body.radius
            if not walls > 2 * body.moving_step + self.params.margin:
                return True
        if shapes is None and not known.has_obstacles:
            return False
        return bool(self._boxed_in(here[None, :], np.array([body.radius]), known, predicted, shapes)[0])

    def _boxed_in(
        self, where: np.ndarray, size: np.ndarray, known: Surroundings, predicted: np.ndarray, shapes=None
    ) -> np.ndarray:
        """Whether each robot (centres ``where``, radii ``size``) has an obstacle or wall, as we know them, within
        two moving steps plus the margin of its surface: too little room to make way for a peer."""
        body = self.body
        room = np.full(len(where), np.inf)
        obstacles = ~known.is_peer
        if obstacles.any():
            offsets = where[:, None, :] - predicted[None, obstacles, :]
            gaps = np.hypot(offsets[..., 0], offsets[..., 1]) - size[:, None] - known.radii[obstacles][None, :]
            room = gaps.min(axis=1)
        if shapes is not None:
            to_shapes = signed_distances(where[:, 0], where[:, 1], shapes).min(axis=0) - size
            room = np.minimum(room, to_shapes)
        if body.bounds is not None:
            xmin, ymin, xmax, ymax = body.bounds
            walls = (
                np.minimum.reduce([where[:, 0] - xmin, where[:, 1] - ymin, xmax - where[:, 0], ymax - where[:, 1]])
                - size
            )
            room = np.minimum(room, walls)
        return ~(room > 2 * body.moving_step + self.params.margin)

    def map_values(self, points: np.ndarray) -> np.ndarray | None:
        if self._map_inputs is None:
            return None
        m = self._map_inputs
        return imaginary_map(
            points,
            target=m["target"],
            centres=m["centres"],
            radii=m["radii"],
            c=m["c"],
            alpha=self.params.alpha,
            b=self.params.b,
            robot_radius=self.body.radius,
            shapes=m["shapes"],
            shape_heights=m["shape_heights"],
        )

    def _last_move(self, tick: int, here: np.ndarray) -> np.ndarray | None:
        """The move actually made since the previous tick (None on the first tick or after a gap)."""
        if self._last is None or tick - self._last[0] != 1:
            return None
        return here - self._last[1]


class TrapMonitor:
    """Trap escape (the paper's Fig. 3): raise c of the surrounding hills while the robot makes no progress.

    Rule: the robot is *trapped* when its distance to the target shrank by less than
    ``trap_progress * moving_step * trap_window`` over the last ``trap_window`` ticks (it is stopped, pushed
    back, or only creeping) while bodies that stand still are on its map. Then the c-factor of each of those
    still bodies (sensed now or remembered) is multiplied by ``trap_gain`` (capped at ``trap_max_gain``) and
    the window restarts. Moving bodies are left alone: a pocket of moving bodies opens by itself, and raising
    a body that drifts over the target would only push the robot away from it.
    The raised hills stay up until the robot is closer to the target than it was when it got trapped (so it
    does not flow straight back into the pocket), or for ``trap_hold`` ticks at most; then each factor decays
    toward 1 by ``trap_decay`` per tick. While any hill is raised the robot also leans to its right
    (``trap_lean``), so it leaves a symmetric pocket by one side instead of balancing on its axis.
    """

    def __init__(self, params: SomaParams, moving_step: float):
        self.window = params.trap_window
        self.min_progress = params.trap_progress * moving_step * params.trap_window
        self.gain, self.max_gain, self.decay = params.trap_gain, params.trap_max_gain, params.trap_decay
        self.held_progress = params.held_progress * moving_step * params.trap_window
        self.hold = params.trap_hold
        self.history: deque[float] = deque(maxlen=self.window + 1)
        self.factors: dict[str, float] = {}
        self.release_distance = np.inf  # below this distance to the target the hills may come down
        self.trapped_at = -1  # tick of the latest escape
        self.escapes = 0
        self.held = False  # little progress over the last window, whatever holds the robot

    def update(self, tick: int, distance: float, still_ids: tuple[str, ...]) -> bool:
        """Feed one tick; True when a trap was detected now and hills were raised."""
        self.history.append(distance)
        if distance < self.release_distance or tick - self.trapped_at > self.hold:
            self.release_distance = np.inf
            self.factors = {k: 1.0 + (f - 1.0) * self.decay for k, f in self.factors.items() if f > 1.0 + 1e-3}
        full = len(self.history) == self.history.maxlen
        progress = self.history[0] - distance if full else np.inf
        self.held = progress < self.held_progress
        if not (progress < self.min_progress and still_ids):
            return False
        for body_id in still_ids:
            self.factors[body_id] = min(self.factors.get(body_id, 1.0) * self.gain, self.max_gain)
        self.release_distance = min(self.release_distance, distance) - self.min_progress
        self.history.clear()
        self.trapped_at = tick
        self.escapes += 1
        return True

    @property
    def escaping(self) -> bool:
        """Hills are raised: the robot is leaving a trap."""
        return bool(self.factors)

    def gains(self, ids: tuple[str, ...]) -> np.ndarray | float:
        """The c-factor of each body (1.0 for all when no hill is raised)."""
        if not self.factors:
            return 1.0
        return np.array([self.factors.get(i, 1.0) for i in ids])


def warm_up() -> None:
    """Compile (or load from the cache) the kernels for the argument types plans use, by making a plan: 3-4 s the
    first time on a machine, ~0.3 s from the cache."""
    terms = MapTerms.relative_to(
        np.zeros(2),
        target=np.array([5.0, 0.0]),
        centres=np.array([[1.0, 0.5]]),
        radii=np.array([0.3]),
        c=1.0,
        robot_radius=0.4,
        alpha=1.0,
        b=1.0,
        reach=0.3,
    )
    soma_map(terms, 0.3, SomaSettings(pop_size=2, migrations=1), np.random.default_rng(0))
