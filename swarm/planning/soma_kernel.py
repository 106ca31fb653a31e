"""SOMA AllToOne over eq. (1), compiled: the whole plan (ten migrations of 40 × 24 candidates, each candidate's
cost) in one call of machine code, with the same random stream as :func:`swarm.planning.soma_search.soma_minimize`.

Why compiled: a plan is ~9 400 candidates × (bodies + pieces) terms; numpy spends as much time per call as on the
arithmetic at these sizes (~30 calls a migration), so the plan cost 0.6 ms at 10 obstacles. Here each term is one
pass of a loop that LLVM vectorises over candidates (bodies outer, candidates inner: no reductions to reorder).

Every term of :func:`swarm.planning.fitness.map_cost` is here, in float32 as there; the results differ from the
numpy path only in the last bits (a magnitude is ``sqrt(x² + y²)`` here, numpy's complex ``abs`` has its own
algorithm per CPU), so this kernel is the reference for every plan and the numpy path is kept for tests only.

Numba compiles on first use and caches the machine code beside this file, or in the user's cache directory when
that is not writable, or else in a private temporary directory; :func:`swarm.planning.planners.soma.warm_up` does
that up front, e.g. in a process that forks agents.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import numpy as np


def _cache_directory() -> None:
    """numba caches beside this file, else in the user's cache directory, and refuses to import a cached function
    when neither is writable (a read-only install under a read-only home): then cache in a private temporary one."""
    if "NUMBA_CACHE_DIR" in os.environ or os.access(Path(__file__).parent, os.W_OK):
        return
    home_cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    if os.access(home_cache if home_cache.exists() else home_cache.parent, os.W_OK):
        return
    os.environ["NUMBA_CACHE_DIR"] = str(Path(tempfile.gettempdir()) / f"swarm-numba-{os.getuid()}")


def _import_njit():
    """numba probes for scipy's BLAS (``numba.np.arraymath`` imports ``scipy.linalg.cython_blas``, for
    ``np.dot`` in compiled code, which this kernel never calls): 0.2 s of every process that loads the kernel where
    scipy is installed (it is, for maps: ``scipy.linalg`` pulls ``numpy.f2py`` in). scipy is hidden while numba and
    that module import, as if it were not installed (numba then takes its BLAS-free paths, which this kernel does not
    reach either way), and imports normally afterwards. The window is process-wide: an ``import scipy`` on another
    thread inside it would fail (a standalone agent imports the kernel on a preload thread while its main thread only
    opens Zenoh, which imports no scipy)."""
    hide = "numba" not in sys.modules and "scipy" not in sys.modules
    if hide:
        sys.modules["scipy"] = None  # type: ignore[assignment]  # "import scipy" raises ImportError
    try:
        import numba.np.arraymath  # noqa: F401  (where the probe is: numba imports it when it first compiles or loads)
        from numba import njit
    finally:
        if hide and "scipy" in sys.modules and sys.modules["scipy"] is None:
            del sys.modules["scipy"]
    return njit


_cache_directory()
njit = _import_njit()  # after the cache directory is settled

__all__ = ["disc_terms", "soma_plan"]

F32 = np.float32


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _segment_distances(x, y, ax, ay, ex, ey, inverse, out):
    """out[k] = distance from (x[k], y[k]) to the segment from (ax, ay) along (ex, ey)."""
    for k in range(x.size):
        dx = x[k] - ax
        dy = y[k] - ay
        t = (dx * ex + dy * ey) * inverse
        t = min(max(t, F32(0.0)), F32(1.0))
        dx -= t * ex
        dy -= t * ey
        out[k] = np.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True, error_model="numpy")
def _signed_distance(x, y, origins, edges, inverse, first, last, closed, half, out, scratch):
    """out[k] = signed distance from candidate k to one shape of an outline (edges first..last-1): the distance to
    its boundary minus its half-thickness, negative inside a closed shape (crossing number)."""
    out[:] = np.inf
    inside = np.zeros(x.size, dtype=np.bool_)
    for e in range(first, last):
        ax, ay = origins[e, 0], origins[e, 1]
        ex, ey = edges[e, 0], edges[e, 1]
        _segment_distances(x, y, ax, ay, ex, ey, inverse[e], scratch)
        for k in range(x.size):
            out[k] = min(out[k], scratch[k])
        if closed:
            by = ay + ey
            slope = ex / (ey if ey != 0 else F32(1.0))
            for k in range(x.size):
                if (ay <= y[k]) != (by <= y[k]) and x[k] < ax + (y[k] - ay) * slope:
                    inside[k] = not inside[k]
    for k in range(x.size):
        d = out[k] - half
        out[k] = -d if inside[k] else d


@njit(cache=True, nogil=True, error_model="numpy")
def _costs(
    x, y, cost, work, terms_f, anchors, reach, heights, guard_limit, guard_weight, shapes, pieces, piece_heights
):
    """cost[k] of candidate (x[k], y[k]): eq. (1) plus the clearance and wall penalties (as fitness.map_cost).
    ``work``: (4, >= n) float32 scratch."""
    alpha, b, penalty, inertia = terms_f[0], terms_f[1], terms_f[2], terms_f[3]
    bias_re, bias_im, curvature, twist_re, twist_im = terms_f[4], terms_f[5], terms_f[6], terms_f[7], terms_f[8]
    has_walls, xmin, ymin, xmax, ymax = terms_f[9], terms_f[10], terms_f[11], terms_f[12], terms_f[13]
    shape_limit, robot_radius, guard_pieces, bodies_from = terms_f[14], terms_f[15], terms_f[16], int(terms_f[17])
    n = x.size
    gap, scratch, segment, nearest = work[0, :n], work[1, :n], work[2, :n], work[3, :n]
    tx, ty = anchors[0, 0], anchors[0, 1]
    for k in range(n):
        dx = x[k] - tx
        dy = y[k] - ty
        cost[k] = np.sqrt(dx * dx + dy * dy) * alpha
    if inertia != 0 and bodies_from == 2:  # anchors[1]: the previous move
        mx, my = anchors[1, 0], anchors[1, 1]
        for k in range(n):
            dx = x[k] - mx
            dy = y[k] - my
            cost[k] += np.sqrt(dx * dx + dy * dy) * inertia
    if curvature != 0 or twist_re != 0 or twist_im != 0 or bias_re != 0 or bias_im != 0:
        # Re(z·(S + conj(B)·z + A·conj(z))): the side bias, and the far hills to second order
        for k in range(n):
            zr, zi = x[k], y[k]
            sr = twist_re * zr - twist_im * zi + bias_re + curvature * zr
            si = twist_re * zi + twist_im * zr + bias_im - curvature * zi
            cost[k] += zr * sr - zi * si
    bodies = anchors.shape[0] - bodies_from
    guards = guard_limit.size
    if guards and penalty != 0:
        for k in range(n):
            scratch[k] = F32(0.0)
    for j in range(bodies):
        ox, oy = anchors[bodies_from + j, 0], anchors[bodies_from + j, 1]
        guarded = j < guards and penalty != 0
        limit = guard_limit[j] if guarded else F32(0.0)
        weight = guard_weight[j] if guarded and guard_weight.size else F32(1.0)
        r, h = reach[j], heights[j]
        for k in range(n):
            dx = x[k] - ox
            dy = y[k] - oy
            d = np.sqrt(dx * dx + dy * dy)
            if guarded:
                scratch[k] = max(scratch[k], (limit - d) * weight)
            g = d - r
            cost[k] += h / (g * g + b)
    if guards and penalty != 0:
        for k in range(n):
            cost[k] += scratch[k] * penalty
    s_origins, s_edges, s_inverse, s_first, s_closed, s_half = shapes
    if s_first.size and penalty != 0:
        for k in range(n):
            scratch[k] = F32(0.0)
        for j in range(s_first.size):
            last = s_first[j + 1] if j + 1 < s_first.size else s_origins.shape[0]
            _signed_distance(
                x, y, s_origins, s_edges, s_inverse, s_first[j], last, s_closed[j], s_half[j], gap, segment
            )
            for k in range(n):
                scratch[k] = max(scratch[k], shape_limit - gap[k])
        for k in range(n):
            cost[k] += scratch[k] * penalty
    p_origins, p_edges, p_inverse, p_first, p_closed, p_half = pieces
    if p_first.size:
        nearest[:] = np.inf
        for j in range(p_first.size):
            last = p_first[j + 1] if j + 1 < p_first.size else p_origins.shape[0]
            _signed_distance(
                x, y, p_origins, p_edges, p_inverse, p_first[j], last, p_closed[j], p_half[j], gap, segment
            )
            h = piece_heights[j]
            for k in range(n):
                nearest[k] = min(nearest[k], gap[k])
                g = max(gap[k] - robot_radius, F32(0.0))
                cost[k] += h / (g * g + b)
        if guard_pieces != 0 and penalty != 0:
            for k in range(n):
                cost[k] += max(shape_limit - nearest[k], F32(0.0)) * penalty
    if has_walls != 0 and penalty != 0:
        for k in range(n):
            outside = (
                max(xmin - x[k], F32(0.0))
                + max(x[k] - xmax, F32(0.0))
                + max(ymin - y[k], F32(0.0))
                + max(y[k] - ymax, F32(0.0))
            )
            cost[k] += penalty * outside


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _project(x, y, radius):
    """Radially onto the disk |z| <= radius, in place."""
    for k in range(x.size):
        magnitude = np.sqrt(x[k] * x[k] + y[k] * y[k])
        scale = radius / max(magnitude, radius)
        x[k] *= scale
        y[k] *= scale


@njit(cache=True, nogil=True, error_model="numpy")
def _soma(init, uniforms, t, thresholds, radius, terms):
    migrations, pop_size, jumps = uniforms.shape
    x_below, both_below = thresholds[0], thresholds[1]
    n = pop_size * jumps
    px = np.empty(pop_size, dtype=np.float32)
    py = np.empty(pop_size, dtype=np.float32)
    for i in range(pop_size):
        px[i] = F32(radius * init[i, 0])
        py[i] = F32(radius * init[i, 1])
    radius32 = F32(radius)
    _project(px, py, radius32)
    fitness = np.empty(pop_size, dtype=np.float32)
    cx = np.empty(n, dtype=np.float32)
    cy = np.empty(n, dtype=np.float32)
    cost = np.empty(n, dtype=np.float32)
    work = np.empty((4, n), dtype=np.float32)
    _costs(px, py, fitness, work, *terms)
    for m in range(migrations):
        leader = np.argmin(fitness)
        lx, ly = px[leader], py[leader]
        for i in range(pop_size):
            x0, y0 = px[i], py[i]
            delta_x, delta_y = lx - x0, ly - y0
            base = i * jumps
            for j in range(jumps):
                # the PRT vector of this jump (soma._prt_masks): x set below x_below, y below both_below or when
                # x is not set; t·1 or t·0 as in numpy's mask × t (a multiply, not a branch: it vectorises)
                u = np.int32(uniforms[m, i, j])
                cx[base + j] = x0 + delta_x * (t[j] * F32(u < x_below))
                cy[base + j] = y0 + delta_y * (t[j] * F32((u < both_below) or (u >= x_below)))
        _project(cx, cy, radius32)
        _costs(cx, cy, cost, work, *terms)
        for i in range(pop_size):
            best = i * jumps
            for j in range(i * jumps + 1, (i + 1) * jumps):
                if cost[j] < cost[best]:
                    best = j
            if cost[best] < fitness[i]:
                fitness[i] = cost[best]
                px[i] = cx[best]
                py[i] = cy[best]
    return px, py, fitness


def soma_plan(init, uniforms, t, thresholds, radius, terms):
    """The final population (x, y, float32, relative to the centre) and its fitness.

    ``init`` (P, 2) float64 in [-1, 1]; ``uniforms`` (M, P, J) uint16, one per jump, turned into its PRT vector by
    ``thresholds`` (int64: below the first, x is set; below the second or not below the first, y is); ``t`` (J,)
    float32 the jump lengths; ``terms`` the tuple :meth:`swarm.planning.fitness.MapTerms.kernel_terms` lays out."""
    return _soma(init, uniforms, t, thresholds, radius, terms)


@njit(cache=True, nogil=True, error_model="numpy")
def disc_terms(rel, radii, heights, slack, weights, keeps_right, robot_radius, reach, smooth_beyond, b):
    """The disc bodies' part of :meth:`swarm.planning.fitness.MapTerms.relative_to`, in one pass over them.

    ``rel`` (n, 2) the bodies' centres relative to the robot; ``slack`` the margin plus each body's reserve.
    A body is *guarded* when some candidate within ``reach`` could come within its slack; one whose gap at the
    origin exceeds ``smooth_beyond`` (and is not guarded) joins the second-order sum (G, A, B: see
    :func:`swarm.planning.fitness._hill_taylor`); the rest are exact. Returns the exact bodies (guarded first) as
    float32 centres, contact distances and heights, the guarded ones' limits and weights, the sum as float64
    (Gx, Gy, A, Re B, Im B), and whether a guarded body keeps right.
    """
    n = rel.shape[0]
    order = np.empty(n, dtype=np.int64)
    guards = 0
    for i in range(n):  # guarded first, in their order
        gap = np.hypot(rel[i, 0], rel[i, 1]) - (radii[i] + robot_radius)
        if gap - slack[i] < reach:
            order[guards] = i
            guards += 1
    exact = guards
    taylor = np.zeros(5)
    leaning = False
    for i in range(n):
        contact = radii[i] + robot_radius
        rho = np.hypot(rel[i, 0], rel[i, 1])
        gap = rho - contact
        if gap - slack[i] < reach:
            leaning = leaning or keeps_right[i]
            continue
        if not gap > smooth_beyond:
            order[exact] = i
            exact += 1
            continue
        ux, uy = -rel[i, 0] / rho, -rel[i, 1] / rho  # from the body toward the origin
        inv = 1.0 / (b + gap * gap)
        radial = -2.0 * heights[i] * gap * inv * inv
        along = heights[i] * inv * inv * (8.0 * gap * gap * inv - 2.0)
        across = radial / rho
        taylor[0] += radial * ux
        taylor[1] += radial * uy
        taylor[2] += 0.25 * (along + across)
        # (along - across) * unit², unit² = (ux² - uy²) + 2i ux uy
        taylor[3] += 0.25 * (along - across) * (ux * ux - uy * uy)
        taylor[4] += 0.25 * (along - across) * (2.0 * ux * uy)
    centres = np.empty((exact, 2), dtype=np.float32)
    contact32 = np.empty(exact, dtype=np.float32)
    heights32 = np.empty(exact, dtype=np.float32)
    limit32 = np.empty(guards, dtype=np.float32)
    weight32 = np.empty(guards, dtype=np.float32)
    for k in range(exact):
        i = order[k]
        centres[k, 0] = rel[i, 0]
        centres[k, 1] = rel[i, 1]
        contact32[k] = radii[i] + robot_radius
        heights32[k] = heights[i]
        if k < guards:
            limit32[k] = radii[i] + robot_radius + slack[i]
            weight32[k] = weights[i]
    return centres, contact32, heights32, limit32, weight32, taylor, leaning
