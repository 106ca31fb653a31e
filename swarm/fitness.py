"""The imaginary map of eq. (1), evaluated for many candidate points at once.

    f(p) = alpha * dis_tar(p) + sum_j (c_j + r_j) / (b + dis_obs_j(p)^2)  [+ safety penalties]

``dis_obs_j`` is the *surface-to-surface gap* between a robot centred at p and body j:
``|p - o_j| - r_j - r_robot``, clipped at 0 inside contact. So a hill's height at contact is (c + r_j)/b,
the same for every robot size, and bigger obstacles are both taller (numerator) and wider (they start
closer to the robot). Points are complex numbers relative to the robot (see :mod:`swarm.soma`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["MapTerms", "map_cost", "hills", "imaginary_map"]

REAL = np.float32
COMPLEX = np.complex64


@dataclass(frozen=True)
class MapTerms:
    """Everything eq. (1) and the penalties need, laid out for broadcasting over candidates.

    Bodies are sorted so that the first ``guards`` of them are those close enough that some candidate within
    reach could come within ``margin`` of them; only those pay the clearance penalty. A body's ``reserve`` is
    room it may still move into this tick (a peer robot's own step): the guard keeps ``margin`` beyond it.
    """

    target: np.complex64
    centres: np.ndarray  # (n, 1) complex, relative to the robot
    reach: np.ndarray  # (n, 1) r_j + r_robot
    heights: np.ndarray  # (n, 1) c_j + r_j
    reserve: np.ndarray  # (guards, 1) extra guard distance per guarded body
    guards: int
    alpha: np.float32
    b: np.float32
    margin: np.float32
    penalty: np.float32
    inertia: np.float32  # cost per metre between the candidate move and the previous move
    last_move: np.complex64
    side_bias: np.complex64  # cost of a move z is Re(z * side_bias): a constant lean to one side, or 0
    # far hills, to second order around the robot: A·|z|² + Re(conj(B)·z²) (their gradient is in side_bias)
    curvature: np.float32
    twist: np.complex64
    walls: tuple[float, float, float, float] | None  # relative xmin, ymin, xmax, ymax for the centre, if near

    @classmethod
    def relative_to(
        cls,
        origin: np.ndarray,
        *,
        target: np.ndarray,
        centres: np.ndarray,
        radii: np.ndarray,
        c: np.ndarray | float,
        robot_radius: float,
        alpha: float,
        b: float,
        margin: float = 0.0,
        penalty: float = 0.0,
        bounds: tuple[float, float, float, float] | None = None,
        reach: float = np.inf,
        inertia: float = 0.0,
        last_move: np.ndarray | None = None,
        keep_right: float = 0.0,
        lean_right: float = 0.0,
        reserve: np.ndarray | None = None,
        keeps_right: np.ndarray | None = None,
        smooth_beyond: float = np.inf,
    ) -> "MapTerms":
        """Terms for candidates within ``reach`` of ``origin`` (absolute coordinates in, relative out).

        The side bias is ``keep_right`` while a guarded body flagged in ``keeps_right`` (default: any) is near,
        plus ``lean_right`` always.

        Hills of unguarded bodies whose gap at the origin exceeds ``smooth_beyond`` metres are summed into one
        second-order Taylor expansion around the origin (exact gradient and Hessian): over a disc of a moving
        step their third-order remainder is far below any difference SOMA ranks, and each such body then costs
        nothing per candidate instead of a row of the (bodies × candidates) arrays.
        """
        origin = np.asarray(origin, dtype=float)
        radii = np.asarray(radii, dtype=float).reshape(-1)
        heights = np.broadcast_to(np.asarray(c, dtype=float), radii.shape) + radii
        rel = np.asarray(centres, dtype=float).reshape(-1, 2) - origin
        contact = radii + robot_radius
        reserve = np.zeros_like(radii) if reserve is None else np.asarray(reserve, dtype=float).reshape(-1)
        near = np.hypot(rel[:, 0], rel[:, 1]) - contact - reserve - margin < reach
        order = np.argsort(~near, kind="stable")  # guarded bodies first
        rel, contact, heights, reserve = rel[order], contact[order], heights[order], reserve[order]
        guards = int(near.sum())
        leaning = near if keeps_right is None else near & np.asarray(keeps_right, dtype=bool).reshape(-1)
        gradient, hessian = np.zeros(2), np.zeros((2, 2))
        if np.isfinite(smooth_beyond) and len(rel):
            far = ~near[order] & (np.hypot(rel[:, 0], rel[:, 1]) - contact > smooth_beyond)
            if far.any():
                gradient, hessian = _hill_taylor(-rel[far], contact[far], heights[far], b)
                keep = ~far
                rel, contact, heights = rel[keep], contact[keep], heights[keep]
        walls = None
        if bounds is not None:
            xmin, ymin, xmax, ymax = bounds
            rel_walls = (
                xmin + robot_radius - origin[0],
                ymin + robot_radius - origin[1],
                xmax - robot_radius - origin[0],
                ymax - robot_radius - origin[1],
            )
            if -rel_walls[0] < reach or -rel_walls[1] < reach or rel_walls[2] < reach or rel_walls[3] < reach:
                walls = rel_walls
        target_rel = np.asarray(target, dtype=float) - origin
        side_bias = 0j
        distance = float(np.hypot(*target_rel))
        lean = lean_right + (keep_right if leaning.any() else 0.0)
        if lean and distance > 0:
            # Re(z * conj(i*u)) is the leftward part of the move z, u the unit vector toward the target
            side_bias = lean * np.conj(1j * complex(target_rel[0], target_rel[1]) / distance)
        side_bias += complex(gradient[0], -gradient[1])  # Re(z * conj(G)) = G · z
        hxx, hxy, hyy = hessian[0, 0], hessian[0, 1], hessian[1, 1]
        return cls(
            target=COMPLEX(complex(target_rel[0], target_rel[1])),
            centres=(rel[:, 0] + 1j * rel[:, 1]).astype(COMPLEX)[:, None],
            reach=contact.astype(REAL)[:, None],
            heights=heights.astype(REAL)[:, None],
            reserve=reserve[:guards].astype(REAL)[:, None],
            guards=guards,
            alpha=REAL(alpha),
            b=REAL(b),
            margin=REAL(margin),
            penalty=REAL(penalty),
            inertia=REAL(inertia if last_move is not None else 0.0),
            last_move=COMPLEX(0.0 if last_move is None else complex(last_move[0], last_move[1])),
            side_bias=COMPLEX(side_bias),
            curvature=REAL(0.25 * (hxx + hyy)),
            twist=COMPLEX(complex(0.25 * (hxx - hyy), -0.5 * hxy)),  # stored conjugated
            walls=walls,
        )


def _hill_taylor(u: np.ndarray, contact: np.ndarray, heights: np.ndarray, b: float) -> tuple[np.ndarray, np.ndarray]:
    """Summed gradient and Hessian at the origin of h_j = H_j / (b + g_j²), g_j = |u_j| − R_j, u_j = origin − o_j."""
    rho = np.hypot(u[:, 0], u[:, 1])
    unit = u / rho[:, None]
    g = rho - contact
    d = b + g * g
    radial = -2.0 * heights * g / d**2  # dh/drho
    along = heights * (8.0 * g * g / d**3 - 2.0 / d**2)  # d2h/drho2
    across = radial / rho  # curvature across the radius
    gradient = (radial[:, None] * unit).sum(axis=0)
    outer = unit[:, :, None] * unit[:, None, :]
    hessian = (along[:, None, None] * outer + across[:, None, None] * (np.eye(2) - outer)).sum(axis=0)
    return gradient, hessian


def map_cost(z: np.ndarray, terms: MapTerms) -> np.ndarray:
    """Cost of each candidate in the 1-D complex array ``z``: eq. (1) plus clearance and wall penalties.

    Inside contact the gap is not clipped at 0 here (unlike :func:`hills`): only guarded bodies can be reached,
    and there the clearance penalty (``penalty`` per metre, 1000 by default) outweighs the hill by far, so the
    clip would change no decision and costs a pass over the (n, K) array.
    """
    # the scalars in ``terms`` are already float32/complex64: no per-call conversions, no upcasts
    cost = np.abs(z - terms.target)
    if terms.alpha != 1:
        cost *= terms.alpha
    if terms.inertia:
        cost += terms.inertia * np.abs(z - terms.last_move)
    if terms.side_bias:
        cost += (z * terms.side_bias).real
    if terms.curvature or terms.twist:
        # A|z|² + Re(conj(B) z²) = Re(z (A conj(z) + conj(B) z)): complex ops only, no strided real/imag passes
        cost += (z * (z * terms.twist + terms.curvature * z.conj())).real
    if terms.centres.size:
        gap = np.abs(z - terms.centres)  # (n, K)
        gap -= terms.reach
        if terms.guards and terms.penalty:
            shortfall = terms.margin - (gap[: terms.guards] - terms.reserve).min(axis=0)
            np.maximum(shortfall, 0.0, out=shortfall)
            shortfall *= terms.penalty
            cost += shortfall
        gap *= gap
        gap += terms.b
        cost += (terms.heights / gap).sum(axis=0)
    if terms.walls is not None and terms.penalty:
        xmin, ymin, xmax, ymax = terms.walls
        x, y = z.real, z.imag
        outside = np.maximum(xmin - x, 0) + np.maximum(x - xmax, 0) + np.maximum(ymin - y, 0) + np.maximum(y - ymax, 0)
        cost += terms.penalty * outside
    return cost


def hills(points: np.ndarray, centres: np.ndarray, radii: np.ndarray, c: float | np.ndarray, b: float, robot_radius: float) -> np.ndarray:
    """The obstacle term of eq. (1) alone at absolute (..., 2) points, in float64 (for maps and tests)."""
    points = np.asarray(points, dtype=float)
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    if centres.size == 0:
        return np.zeros(points.shape[:-1])
    gap = np.linalg.norm(points[..., None, :] - centres, axis=-1) - radii - robot_radius
    gap = np.maximum(gap, 0.0)
    return ((np.broadcast_to(c, radii.shape) + radii) / (b + gap * gap)).sum(axis=-1)


def imaginary_map(
    points: np.ndarray,
    *,
    target: np.ndarray,
    centres: np.ndarray,
    radii: np.ndarray,
    c: float | np.ndarray,
    alpha: float,
    b: float,
    robot_radius: float,
) -> np.ndarray:
    """Eq. (1) at absolute (..., 2) points, float64, without the safety penalties (the map a user looks at)."""
    points = np.asarray(points, dtype=float)
    sunken = alpha * np.linalg.norm(points - np.asarray(target, dtype=float), axis=-1)
    return sunken + hills(points, centres, radii, c, b, robot_radius)
