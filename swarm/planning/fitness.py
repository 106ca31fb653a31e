"""The imaginary map of eq. (1), evaluated for many candidate points at once.

    f(p) = alpha * dis_tar(p) + sum_j (c_j + r_j) / (b + dis_obs_j(p)^2)  [+ safety penalties]

``dis_obs_j`` is the *surface-to-surface gap* between a robot centred at p and body j:
``|p - o_j| - r_j - r_robot``, clipped at 0 inside contact. So a hill's height at contact is (c + r_j)/b,
the same for every robot size, and bigger obstacles are both taller (numerator) and wider (they start
closer to the robot). Points are complex numbers relative to the robot (see :mod:`swarm.planning.soma_search`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm.geometry.outline import Outline, signed_distances
from swarm.planning.kernel import compiled_kernel

__all__ = ["MapTerms", "hills", "imaginary_map", "map_cost", "shape_hills"]

REAL = np.float32
COMPLEX = np.complex64


@dataclass(frozen=True)
class MapTerms:
    """Everything eq. (1) and the penalties need, laid out for broadcasting over candidates.

    Bodies are sorted so that the first ``guards`` of them are those close enough that some candidate within
    reach could come within ``margin`` of them; only those pay the clearance penalty. A body's ``reserve`` is
    room it may still move into this tick (a peer robot's own step): the guard keeps ``margin`` beyond it.
    """

    # (1 + moving + n, 1) complex: the target, the previous move if inertia applies, then the n bodies' centres,
    # so that one pass gives every distance a candidate needs
    anchors: np.ndarray
    bodies_from: int  # the row of the first body in ``anchors``
    reach: np.ndarray  # (n, 1) r_j + r_robot
    heights: np.ndarray  # (n, 1) c_j + r_j
    guard_limit: np.ndarray  # (guards, 1) centre distance below which a guarded body's clearance falls short
    guard_weight: np.ndarray | None  # (guards, 1) factor on the penalty per guarded body, None: all 1
    guards: int
    alpha: np.float32
    b: np.float32
    penalty: np.float32
    inertia: np.float32  # cost per metre between the candidate move and the previous move
    side_bias: np.complex64  # cost of a move z is Re(z * side_bias): a constant lean to one side, or 0
    # far hills, to second order around the robot: A·|z|² + Re(conj(B)·z²) (their gradient is in side_bias)
    curvature: np.float32  # A
    twist: np.complex64  # conj(B)
    walls: tuple[float, float, float, float] | None  # relative xmin, ymin, xmax, ymax for the centre, if near
    # shapes (boxes, polygons, walls) relative to the robot, float32: those within reach are guarded whole (their
    # inside counts), and each piece of their surfaces on the robot's map is a hill (docs/method.md)
    guarded_shapes: Outline | None = None
    pieces: Outline | None = None
    piece_heights: np.ndarray | None = None  # (pieces, 1) c_j
    shape_limit: np.float32 | None = None  # signed distance from the centre below which the margin is not kept
    robot_radius: np.float32 | None = None
    guard_pieces: bool = False  # the clearance guard is taken over the exact pieces (no whole shapes given)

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
        guard_weights: np.ndarray | None = None,
        shapes: Outline | None = None,
        pieces: Outline | None = None,
        piece_c: np.ndarray | float = 1.0,
        guard_pieces: bool = False,
    ) -> MapTerms:
        """Terms for candidates within ``reach`` of ``origin`` (absolute coordinates in, relative out).

        ``guard_weights`` (per body, default 1) scale the clearance penalty of each guarded body.
        The side bias is ``keep_right`` while a guarded body flagged in ``keeps_right`` (default: any) is near,
        plus ``lean_right`` always.

        Hills of unguarded bodies whose gap at the origin exceeds ``smooth_beyond`` metres are summed into one
        second-order Taylor expansion around the origin (exact gradient and Hessian): over a disc of a moving
        step their third-order remainder is far below any difference SOMA ranks, and each such body then costs
        nothing per candidate instead of a row of the (bodies × candidates) arrays.

        ``shapes`` (absolute) are guarded like bodies when some candidate within ``reach`` could come within
        ``margin`` of them; each of the ``pieces`` of their surfaces is a hill of height ``piece_c``. Both are
        evaluated exactly. With ``guard_pieces`` (and no ``shapes``: open surfaces, such as a scan's) the pieces
        themselves are guarded, from the same distances as their hills: the pieces left out of the exact ones lie
        beyond ``smooth_beyond``, farther than any candidate's shortfall can reach when it exceeds reach + margin.
        """
        ox, oy = float(origin[0]), float(origin[1])
        # contiguous: the compiled pass takes C-ordered arrays only (one compilation, not one per memory layout)
        radii = np.ascontiguousarray(radii, dtype=float).reshape(-1)
        n = len(radii)
        rel = np.asarray(centres, dtype=float).reshape(-1, 2) - (ox, oy)
        slack = np.full(n, margin, dtype=float)
        if reserve is not None:
            slack += np.asarray(reserve, dtype=float).reshape(-1)
        c = np.asarray(c, dtype=float)
        # the compiled pass reads every per-body array by index, unchecked: their lengths are checked here
        for name, given in (("centres", len(rel)), ("reserve", len(slack)), ("c", c.size if c.ndim else n)):
            if given != n:
                raise ValueError(f"MapTerms.relative_to: {name} has {given} entries for {n} bodies")
        for name, values in (("guard_weights", guard_weights), ("keeps_right", keeps_right)):
            if values is not None and np.size(values) != n:
                raise ValueError(f"MapTerms.relative_to: {name} has {np.size(values)} entries for {n} bodies")
        bodies, contact, heights, limit, weight, taylor, leaning = compiled_kernel().disc_terms(
            rel,
            radii,
            radii + c,  # c: one value, or one per body
            slack,
            _all(_ONES, n) if guard_weights is None else np.ascontiguousarray(guard_weights, dtype=float).reshape(-1),
            _all(_TRUES, n) if keeps_right is None else np.ascontiguousarray(keeps_right, dtype=bool).reshape(-1),
            float(robot_radius),
            float(reach),
            float(smooth_beyond),
            float(b),
        )
        guards = len(limit)
        gradient, curvature, twist = complex(taylor[0], taylor[1]), float(taylor[2]), complex(taylor[3], taylor[4])
        shape_terms: dict = {}
        if pieces is not None and len(pieces):
            exact_pieces, piece_heights, *taylor = _piece_hills(
                pieces, piece_c, (ox, oy), robot_radius=robot_radius, b=b, smooth=smooth_beyond
            )
            shape_terms["pieces"], shape_terms["piece_heights"] = exact_pieces, piece_heights
            gradient, curvature, twist = gradient + taylor[0], curvature + taylor[1], twist + taylor[2]
        walls = None
        if bounds is not None:
            xmin, ymin, xmax, ymax = bounds
            rel_walls = (
                xmin + robot_radius - ox,
                ymin + robot_radius - oy,
                xmax - robot_radius - ox,
                ymax - robot_radius - oy,
            )
            if -rel_walls[0] < reach or -rel_walls[1] < reach or rel_walls[2] < reach or rel_walls[3] < reach:
                walls = rel_walls
        to_target = complex(float(target[0]) - ox, float(target[1]) - oy)
        side_bias = 0j
        distance = abs(to_target)
        lean = lean_right + (keep_right if leaning else 0.0)
        if lean and distance > 0:
            # Re(z * conj(i*u)) is the leftward part of the move z, u the unit vector toward the target
            side_bias = lean * (1j * to_target / distance).conjugate()
        side_bias += gradient.conjugate()  # Re(z * conj(G)) = G · z
        moving = last_move is not None and inertia > 0
        anchors = np.empty((1 + moving + len(bodies), 1), dtype=COMPLEX)
        anchors[0] = to_target
        if moving:
            anchors[1] = complex(last_move[0], last_move[1])
        anchors[1 + moving :, 0].view(REAL).reshape(-1, 2)[:] = bodies
        if shapes is not None and len(shapes):
            shape_terms["guarded_shapes"] = _guarded_shapes(
                shapes, (ox, oy), robot_radius=robot_radius, margin=margin, reach=reach
            )
        if guard_pieces and shapes is None and "pieces" in shape_terms and smooth_beyond > reach + margin:
            shape_terms["guard_pieces"] = shape_terms["pieces"] is not None
        elif guard_pieces and pieces is not None and len(pieces) and shapes is None:
            shape_terms["guarded_shapes"] = _guarded_shapes(
                pieces, (ox, oy), robot_radius=robot_radius, margin=margin, reach=reach
            )
        if shape_terms:
            shape_terms["shape_limit"] = REAL(robot_radius + margin)
            shape_terms["robot_radius"] = REAL(robot_radius)
        return cls(
            anchors=anchors,
            bodies_from=1 + moving,
            reach=contact[:, None],
            heights=heights[:, None],
            guard_limit=limit[:, None],
            guard_weight=None if guard_weights is None else weight[:, None],
            guards=guards,
            alpha=REAL(alpha),
            b=REAL(b),
            penalty=REAL(penalty),
            inertia=REAL(inertia if moving else 0.0),
            side_bias=COMPLEX(side_bias),
            curvature=REAL(curvature),
            twist=COMPLEX(twist.conjugate()),
            walls=walls,
            **shape_terms,
        )

    def kernel_terms(self) -> tuple:
        """These terms as the compiled kernel takes them (:func:`swarm.planning.soma_kernel.soma_plan`)."""
        walls = self.walls if self.walls is not None and self.penalty else None
        scalars = np.array(
            [
                self.alpha,
                self.b,
                self.penalty,
                self.inertia,
                self.side_bias.real,
                self.side_bias.imag,
                self.curvature,
                self.twist.real,
                self.twist.imag,
                walls is not None,
                *(walls or (0.0, 0.0, 0.0, 0.0)),
                self.shape_limit or 0.0,
                self.robot_radius or 0.0,
                self.guard_pieces,
                self.bodies_from,
            ],
            dtype=REAL,
        )
        empty = np.zeros(0, dtype=REAL)
        return (
            scalars,
            self.anchors.reshape(-1).view(REAL).reshape(-1, 2),
            self.reach.reshape(-1),
            self.heights.reshape(-1),
            self.guard_limit.reshape(-1),
            empty if self.guard_weight is None else self.guard_weight.reshape(-1),
            _NO_OUTLINE if self.guarded_shapes is None else _kernel_outline(self.guarded_shapes),
            _NO_OUTLINE if self.pieces is None else _kernel_outline(self.pieces),
            empty if self.piece_heights is None else self.piece_heights.reshape(-1),
        )


_NO_POINTS = np.zeros((0, 2), dtype=REAL)
# an outline's arrays as the kernel takes them (origins, edges, 1/|edge|², first edges, closed, half-thickness)
_NO_INDEX, _NO_FLAGS, _NO_VALUES = np.zeros(0, np.int64), np.zeros(0, np.bool_), np.zeros(0, REAL)
_NO_OUTLINE = (_NO_POINTS, _NO_POINTS, _NO_VALUES, _NO_INDEX, _NO_FLAGS, _NO_VALUES)


def _kernel_outline(outline: Outline) -> tuple:
    return (
        np.ascontiguousarray(outline.origins, dtype=REAL),
        np.ascontiguousarray(outline.edges, dtype=REAL),
        np.ascontiguousarray(outline.inverse_length2, dtype=REAL),
        np.ascontiguousarray(outline.first_edge, dtype=np.int64),
        np.ascontiguousarray(outline.closed, dtype=np.bool_),
        np.ascontiguousarray(outline.half_thickness, dtype=REAL),
    )


_ONES, _TRUES = np.ones(256), np.ones(256, dtype=bool)


def _all(filled: np.ndarray, n: int) -> np.ndarray:
    """n copies of a constant (a weight or flag not given): a slice of ``filled`` when it is long enough."""
    return filled[:n] if n <= len(filled) else np.full(n, filled[0])


def _guarded_shapes(
    shapes: Outline, origin: tuple[float, float], *, robot_radius: float, margin: float, reach: float
) -> Outline | None:
    """The shapes some candidate within ``reach`` could come within ``margin`` of, relative, in float32."""
    relative = shapes.shifted(origin)
    at_origin = signed_distances(np.zeros(1), np.zeros(1), relative)[:, 0] - robot_radius
    guarded = np.flatnonzero(at_origin - margin < reach).tolist()
    return relative.select(guarded).shifted((0.0, 0.0), dtype=REAL) if guarded else None


def _piece_hills(
    pieces: Outline, c: np.ndarray | float, origin: tuple[float, float], *, robot_radius: float, b: float, smooth: float
) -> tuple[Outline | None, np.ndarray | None, complex, float, complex]:
    """The hills of straight surface pieces (one edge each): those whose gap at the origin exceeds ``smooth``
    to second order (as :func:`_hill_taylor`, around the piece's point closest to the origin), the rest exact.
    Returns the exact pieces (relative, float32), their heights, and the far ones' gradient and Hessian terms."""
    heights = np.broadcast_to(np.asarray(c, dtype=float), (len(pieces),))
    a = pieces.origins - np.asarray(origin, dtype=float)
    e = pieces.edges
    t = np.clip(-(a * e).sum(axis=1) * pieces.inverse_length2, 0.0, 1.0)
    foot = a + t[:, None] * e
    contact = robot_radius + pieces.half_thickness
    gap = np.hypot(foot[:, 0], foot[:, 1]) - contact
    far = gap > smooth
    gradient, curvature, twist = 0j, 0.0, 0j
    if far.any():
        w = -(foot[far, 0] + 1j * foot[far, 1])
        flat = (t[far] > 0.0) & (t[far] < 1.0)
        gradient, curvature, twist = _hill_taylor(w, contact[far], heights[far], b, flat)
    near = np.flatnonzero(~far).tolist()
    if not near:
        return None, None, gradient, curvature, twist
    exact = pieces.shifted(origin).select(near).shifted((0.0, 0.0), dtype=REAL)
    return exact, heights[near].astype(REAL)[:, None], gradient, curvature, twist


def _hill_taylor(
    w: np.ndarray, contact: np.ndarray, heights: np.ndarray, b: float, flat: np.ndarray | None = None
) -> tuple[complex, float, complex]:
    """The far hills h_j = H_j / (b + g_j²), g_j = |w_j| − R_j, to second order at the origin, summed.

    ``w_j`` = origin − o_j as complex numbers. Returns the gradient G (as gx + i·gy), and the Hessian as
    A = (hxx + hyy)/4 and B = (hxx − hyy)/4 + i·hxy/2, so that ½ zᵀHz = A|z|² + Re(conj(B)·z²). For a radial
    function the Hessian is h'' ûûᵀ + (h'/ρ)(I − ûûᵀ), which in complex form is the sums below (û = w/ρ).
    Where ``flat`` is true, o_j is the foot of the perpendicular on a straight surface: the distance changes
    along û only, and the term across the radius vanishes.
    """
    rho = np.abs(w)
    g = rho - contact
    inv = 1.0 / (b + g * g)
    radial = -2.0 * heights * g * inv * inv  # dh/drho
    along = heights * inv * inv * (8.0 * g * g * inv - 2.0)  # d2h/drho2
    across = radial / rho  # curvature across the radius
    if flat is not None:
        across = np.where(flat, 0.0, across)
    unit = w / rho
    return (
        complex((radial * unit).sum()),
        0.25 * float((along + across).sum()),
        0.25 * complex(((along - across) * unit * unit).sum()),
    )


def map_cost(z: np.ndarray, terms: MapTerms) -> np.ndarray:
    """Cost of each candidate in the 1-D complex array ``z``: eq. (1) plus clearance and wall penalties.

    Inside contact the gap is not clipped at 0 here (unlike :func:`hills`): only guarded bodies can be reached,
    and there the clearance penalty (``penalty`` per metre, 1000 by default) outweighs the hill by far, so the
    clip would change no decision and costs a pass over the (n, K) array.
    """
    # the scalars in ``terms`` are already float32/complex64: no per-call conversions, no upcasts. At ~1000
    # candidates numpy's per-call cost is about what the arithmetic costs, so fewer, in-place calls win.
    distances = np.abs(z - terms.anchors)  # (anchors, K): to the target, the previous move, the bodies
    cost = distances[0] * terms.alpha if terms.alpha != 1 else distances[0].copy()
    if terms.inertia:
        distances[1] *= terms.inertia
        cost += distances[1]
    if terms.curvature or terms.twist:
        # Re(z·S) + A|z|² + Re(conj(B)·z²) = Re(z·(S + conj(B)·z + A·conj(z))): complex ops, no strided passes
        shape = z * terms.twist
        shape += terms.side_bias
        shape += terms.curvature * z.conj()
        shape *= z
        cost += shape.real
    elif terms.side_bias:
        cost += (z * terms.side_bias).real
    if len(terms.anchors) > terms.bodies_from:
        gap = distances[terms.bodies_from :]  # (n, K) centre distances
        if terms.guards and terms.penalty:
            # max(0, max_j(reach_j + reserve_j + margin - distance_j)): the worst clearance shortfall
            short = terms.guard_limit - gap[: terms.guards]
            if terms.guard_weight is not None:
                short *= terms.guard_weight
            shortfall = short.max(axis=0, initial=0.0)
            shortfall *= terms.penalty
            cost += shortfall
        gap -= terms.reach
        gap *= gap
        gap += terms.b
        np.divide(terms.heights, gap, out=gap)
        cost += gap.sum(axis=0)
    if terms.guarded_shapes is not None or terms.pieces is not None:
        cost += _shape_cost(z, terms)
    if terms.walls is not None and terms.penalty:
        xmin, ymin, xmax, ymax = terms.walls
        x, y = z.real, z.imag
        outside = np.maximum(xmin - x, 0) + np.maximum(x - xmax, 0) + np.maximum(ymin - y, 0) + np.maximum(y - ymax, 0)
        cost += terms.penalty * outside
    return cost


def _shape_cost(z: np.ndarray, terms: MapTerms) -> np.ndarray:
    """The shapes' clearance penalty and their pieces' hills at the candidates z."""
    total = np.zeros(z.shape, dtype=REAL)
    if terms.guarded_shapes is not None and terms.penalty:
        short = terms.shape_limit - signed_distances(z.real, z.imag, terms.guarded_shapes)
        shortfall = short.max(axis=0, initial=0.0)
        shortfall *= terms.penalty
        total += shortfall
    if terms.pieces is not None:
        gap = signed_distances(z.real, z.imag, terms.pieces)
        if terms.guard_pieces and terms.penalty:
            shortfall = terms.shape_limit - gap.min(axis=0)
            np.maximum(shortfall, 0.0, out=shortfall)
            shortfall *= terms.penalty
            total += shortfall
        gap -= terms.robot_radius
        np.maximum(gap, 0.0, out=gap)
        gap *= gap
        gap += terms.b
        np.divide(terms.piece_heights, gap, out=gap)
        total += gap.sum(axis=0)
    return total


def shape_hills(points: np.ndarray, shapes: Outline, heights: np.ndarray, b: float, robot_radius: float) -> np.ndarray:
    """The shapes' term of eq. (1) at absolute (..., 2) points, float64 (for maps)."""
    points = np.asarray(points, dtype=float)
    flat = points.reshape(-1, 2)
    if not len(shapes):
        return np.zeros(points.shape[:-1])
    gap = np.maximum(signed_distances(flat[:, 0], flat[:, 1], shapes) - robot_radius, 0.0)
    values = (np.asarray(heights, dtype=float).reshape(-1, 1) / (b + gap * gap)).sum(axis=0)
    return values.reshape(points.shape[:-1])


def hills(
    points: np.ndarray, centres: np.ndarray, radii: np.ndarray, c: float | np.ndarray, b: float, robot_radius: float
) -> np.ndarray:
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
    shapes: Outline | None = None,
    shape_heights: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. (1) at absolute (..., 2) points, float64, without the safety penalties (the map a user looks at)."""
    points = np.asarray(points, dtype=float)
    sunken = alpha * np.linalg.norm(points - np.asarray(target, dtype=float), axis=-1)
    values = sunken + hills(points, centres, radii, c, b, robot_radius)
    if shapes is not None and len(shapes):
        values += shape_hills(points, shapes, shape_heights, b, robot_radius)
    return values
