"""A hard last line of safety between robots: the mutual half-gap rule (a buffered Voronoi cell), pure functions.

For each sensed peer j (centre p_j, radius r_j) of a robot at p with radius r: d = |p_j - p|, n = (p_j - p) / d;
the robot's move v this tick keeps v·n <= max((d - r - r_j) / 2 - EPSILON, 0) — it stays in its own half of the
gap between the two bodies. If both robots of a pair obey it with the same tick's positions and move straight and
at once (the world's holonomic move: straight to the waypoint, clipped to the moving step and the bounds), then at
every instant t of the tick their centres' separation along n is at least r + r_j + 2·EPSILON, so they cannot
touch (docs/method.md, "A hard rule between robots"); two already closer than that at least do not close in.

The feasible moves are convex (half-planes, the step's disc and the bounds' box) and contain "hold", so a feasible
waypoint always exists: :func:`half_gap_waypoint` keeps the planner's waypoint when its move (as the world will
clip it) is feasible, bit for bit, and otherwise returns the feasible point closest to it (``fit="project"``) or
the waypoint's move shortened to its largest feasible fraction (``fit="shorten"``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["EPSILON", "half_gap_limits", "half_gap_waypoint", "world_move"]

EPSILON = 1e-6  # metres each robot keeps short of the middle of a gap: rounding, never a contact
_SLACK = 1e-12  # metres a candidate may overshoot a constraint by rounding (far below EPSILON)


def world_move(
    here: np.ndarray,
    waypoint: np.ndarray,
    moving_step: float,
    bounds: tuple[float, float, float, float] | None,
    radius: float,
) -> np.ndarray:
    """The move the world makes of a holonomic robot at ``here`` given ``waypoint``: straight, clipped to the
    moving step, then its end clipped into the bounds less the radius (swarm/core/simulation.py, World._jump)."""
    move = np.asarray(waypoint, dtype=float) - here
    length = math.hypot(float(move[0]), float(move[1]))
    if length > moving_step:
        move = move * (moving_step / length)
    if bounds is None:
        return move
    xmin, ymin, xmax, ymax = bounds
    end = np.clip(here + move, [xmin + radius, ymin + radius], [xmax - radius, ymax - radius])
    return end - here


def half_gap_limits(
    here: np.ndarray, radius: float, peers: np.ndarray, peer_radii: np.ndarray, epsilon: float = EPSILON
) -> tuple[np.ndarray, np.ndarray]:
    """Each peer's constraint v·n <= limit on our move v: the unit normals n (k, 2) toward the peers and the
    limits (k,), max((d - r - r_j)/2 - epsilon, 0). A peer at our very centre (d = 0) has no direction: its
    normals are those of four half-planes with limit 0, which only "hold" satisfies."""
    offsets = np.asarray(peers, dtype=float).reshape(-1, 2) - here
    d = np.hypot(offsets[:, 0], offsets[:, 1])
    limits = np.maximum(0.5 * (d - radius - np.asarray(peer_radii, dtype=float)) - epsilon, 0.0)
    on_top = ~(d > 0.0)
    if not on_top.any():
        return offsets / d[:, None], limits
    normals = offsets[~on_top] / d[~on_top, None]
    hold = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    return np.vstack([normals, hold]), np.concatenate([limits[~on_top], np.zeros(4)])


def half_gap_waypoint(
    here: np.ndarray,
    waypoint: np.ndarray,
    radius: float,
    moving_step: float,
    peers: np.ndarray,
    peer_radii: np.ndarray,
    bounds: tuple[float, float, float, float] | None = None,
    fit: str = "project",
    epsilon: float = EPSILON,
) -> tuple[np.ndarray, bool]:
    """``waypoint`` made safe by the half-gap rule against ``peers`` (centres (k, 2), radii (k,)), and whether it
    had to change. Unchanged (the same array) when the move the world will make toward it is feasible."""
    here = np.asarray(here, dtype=float)
    if not len(peer_radii):
        return waypoint, False
    normals, limits = half_gap_limits(here, radius, peers, peer_radii, epsilon)
    binding = limits < moving_step  # the others hold for every move within the step
    if not binding.any():
        return waypoint, False
    normals, limits = normals[binding], limits[binding]
    move = world_move(here, waypoint, moving_step, bounds, radius)
    along = normals @ move
    if bool((along <= limits).all()):
        return waypoint, False
    if fit == "shorten":
        over = along > limits
        fraction = float(np.min(limits[over] / along[over]))
        return here + max(fraction, 0.0) * move, True
    if fit != "project":
        raise ValueError(f"fit must be 'project' or 'shorten', not {fit!r}")
    return here + _project(move, normals, limits, moving_step, here, radius, bounds), True


def _project(
    goal: np.ndarray,
    normals: np.ndarray,
    limits: np.ndarray,
    step: float,
    here: np.ndarray,
    radius: float,
    bounds: tuple[float, float, float, float] | None,
) -> np.ndarray:
    """The point of {v : v·n_k <= l_k, |v| <= step, here + v within the bounds} nearest ``goal``: it is the goal's
    projection onto one constraint's boundary, or a corner of two (line and line, line and circle), or hold; all
    candidates are tried and the nearest feasible one wins (a 2-D problem with a handful of constraints)."""
    if bounds is not None:  # the box as four more half-planes on the move
        xmin, ymin, xmax, ymax = bounds
        box_n = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        box_l = np.array(
            [xmax - radius - here[0], here[0] - xmin - radius, ymax - radius - here[1], here[1] - ymin - radius]
        )
        keep = box_l < step
        normals, limits = np.vstack([normals, box_n[keep]]), np.concatenate([limits, np.maximum(box_l[keep], 0.0)])
    candidates = [np.zeros(2)]
    length = math.hypot(float(goal[0]), float(goal[1]))
    if length > 0.0:
        candidates.append(goal * min(1.0, step / length))
    k = len(limits)
    for a in range(k):
        n, lim = normals[a], limits[a]
        candidates.append(goal - (float(n @ goal) - lim) * n)  # onto the line
        # the line meets the circle at lim·n ± t·tangent
        t2 = step * step - lim * lim
        if t2 >= 0.0:
            tangent = np.array([-n[1], n[0]])
            t = math.sqrt(t2)
            candidates += [lim * n + t * tangent, lim * n - t * tangent]
        for b in range(a + 1, k):
            m = normals[b]
            det = n[0] * m[1] - n[1] * m[0]
            if abs(det) > 1e-12:
                other = limits[b]
                candidates.append(np.array([(lim * m[1] - other * n[1]) / det, (n[0] * other - m[0] * lim) / det]))
    points = np.array(candidates)
    feasible = ((points @ normals.T) <= limits + _SLACK).all(axis=1) & (
        np.hypot(points[:, 0], points[:, 1]) <= step * (1.0 + 1e-12)
    )
    points = points[feasible]  # never empty: hold is feasible
    best = points[np.argmin(np.hypot(points[:, 0] - goal[0], points[:, 1] - goal[1]))]
    return best
