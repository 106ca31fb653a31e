"""The compiled SOMA kernel against its specification: fitness.map_cost and soma.soma_minimize in numpy."""

import subprocess
import sys

import numpy as np
import pytest

from swarm.geometry.outline import Outline
from swarm.planning.fitness import MapTerms, map_cost
from swarm.planning.soma_kernel import _costs
from swarm.planning.soma_search import SomaSettings, _prt_masks, prt_thresholds, soma_map, soma_minimize, uniform16

TABLE3 = SomaSettings()


def random_terms(seed: int) -> MapTerms:
    """A robot at (1, 2) with every kind of term: discs (some guarded, peers with reserves and weights, far ones in
    the Taylor sum), boxes / polygons / walls whole, surface pieces with markers, the arena's walls, inertia."""
    rng = np.random.default_rng(seed)
    here = np.array([1.0, 2.0])
    n = int(rng.integers(0, 14))
    centres = here + rng.uniform(-4.0, 4.0, (n, 2))
    radii = rng.uniform(0.1, 0.8, n)
    peer = rng.random(n) < 0.3
    with_shapes = seed % 3 != 0
    scanned = seed % 3 == 2
    shapes = pieces = None
    if with_shapes:
        box = here + rng.uniform(-2, 2, 2) + np.array([[-0.5, -0.3], [0.5, -0.3], [0.5, 0.3], [-0.5, 0.3]])
        triangle = here + rng.uniform(-3, 3, 2) + np.array([[0.0, 0.0], [1.0, 0.2], [0.3, 1.1]])
        wall = here + rng.uniform(-3, 3, 2) + np.array([[0.0, 0.0], [2.0, 0.5], [2.5, 2.0]])
        shapes = Outline.of([box, triangle, wall], [True, True, False], [0.0, 0.0, 0.05])
        starts = here + rng.uniform(-3.0, 3.0, (9, 2))
        segments = np.stack([starts, starts + rng.uniform(-0.4, 0.4, (9, 2))], axis=1)
        segments[0, 1] = segments[0, 0]  # a lone return: a point
        pieces = Outline.of_segments(segments, rng.uniform(0.0, 0.3, 9))
    return MapTerms.relative_to(
        here,
        target=here + rng.uniform(-30.0, 30.0, 2),
        centres=centres,
        radii=radii,
        c=rng.uniform(0.5, 3.0, n),
        robot_radius=0.4,
        alpha=float(rng.uniform(0.5, 2.0)),
        b=float(rng.uniform(0.5, 3.0)),
        margin=0.1,
        penalty=1000.0 if seed % 4 else 0.0,
        bounds=(0.5, 1.5, 4.0, 5.0) if seed % 2 else None,
        reach=0.3,
        inertia=0.2 if seed % 5 else 0.0,
        last_move=rng.uniform(-0.3, 0.3, 2),
        keep_right=0.05,
        lean_right=0.02 if seed % 7 == 0 else 0.0,
        reserve=np.where(peer, 0.3, 0.0),
        guard_weights=np.where(peer, 0.5, 1.0),
        keeps_right=peer,
        smooth_beyond=2.0 if seed % 2 else np.inf,
        shapes=None if scanned else shapes,
        pieces=pieces,
        piece_c=rng.uniform(0.5, 2.0, 9) if pieces is not None else 1.0,
        guard_pieces=scanned,
    )


def kernel_cost(z: np.ndarray, terms: MapTerms) -> np.ndarray:
    out = np.empty(z.size, dtype=np.float32)
    _costs(z.real.copy(), z.imag.copy(), out, np.empty((4, z.size), dtype=np.float32), *terms.kernel_terms())
    return out


@pytest.mark.parametrize("seed", range(24))
def test_the_kernel_costs_what_map_cost_costs(seed):
    terms = random_terms(seed)
    rng = np.random.default_rng(100 + seed)
    z = (rng.uniform(-0.6, 0.6, 3000) + 1j * rng.uniform(-0.6, 0.6, 3000)).astype(np.complex64)
    reference = map_cost(z.copy(), terms)
    # float32 both: the magnitudes round differently (numpy's complex abs has its own algorithm per CPU)
    np.testing.assert_allclose(kernel_cost(z, terms), reference, rtol=2e-5, atol=2e-5)


def test_every_kind_of_term_is_exercised():
    kinds = {"shapes": 0, "pieces": 0, "guard_pieces": 0, "walls": 0, "inertia": 0, "taylor": 0, "guards": 0}
    for seed in range(24):
        t = random_terms(seed)
        kinds["shapes"] += t.guarded_shapes is not None
        kinds["pieces"] += t.pieces is not None
        kinds["guard_pieces"] += t.guard_pieces
        kinds["walls"] += t.walls is not None
        kinds["inertia"] += bool(t.inertia)
        kinds["taylor"] += bool(t.curvature)
        kinds["guards"] += t.guards > 0
    assert all(count >= 3 for count in kinds.values()), kinds


def test_the_kernel_draws_the_prt_vectors_of_the_numpy_path():
    rng = np.random.default_rng(3)
    u = uniform16(rng, (10, 40, 24))
    mask_x, mask_y = _prt_masks(u, 0.1)
    x_below, both_below = prt_thresholds(0.1)
    assert np.array_equal(mask_x, u < x_below)
    assert np.array_equal(mask_y, (u < both_below) | (u >= x_below))
    assert (mask_x | mask_y).all()  # no jump wasted in place


@pytest.mark.parametrize("seed", range(12))
def test_soma_map_is_soma_minimize_of_map_cost(seed):
    """The same algorithm and random stream: the same plan up to float32 rounding (a near tie between two
    candidates may go either way, so the best costs are compared, and the generators end in the same state)."""
    terms = random_terms(seed)
    fast_rng, slow_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    fast = soma_map(terms, 0.3, TABLE3, fast_rng)
    slow = soma_minimize(lambda z: map_cost(z, terms), 0.3, TABLE3, slow_rng)
    assert fast.evaluations == slow.evaluations == 40 + 10 * 40 * 24
    assert fast.best_cost == pytest.approx(slow.best_cost, rel=1e-4, abs=1e-4)
    assert abs(fast.best) <= 0.3 + 1e-6
    assert fast_rng.bit_generator.state == slow_rng.bit_generator.state


def test_soma_map_finds_the_minimum_of_a_bowl():
    # no bodies: the map is the cone alpha*|z - target|, the best point is on the disk's rim toward the target
    terms = MapTerms.relative_to(
        np.zeros(2), target=np.array([3.0, 4.0]), centres=np.zeros((0, 2)), radii=np.zeros(0), c=1.0,
        robot_radius=0.4, alpha=1.0, b=1.0, reach=0.3,
    )  # fmt: skip
    result = soma_map(terms, 0.3, TABLE3, np.random.default_rng(0))
    assert abs(result.best - 0.3 * (0.6 + 0.8j)) < 0.02
    assert result.best_cost == pytest.approx(5.0 - 0.3, abs=1e-3)


@pytest.mark.parametrize("seed", range(8))
def test_disc_terms_sort_and_sum_the_bodies_as_specified(seed):
    """The compiled pass against the rule in plain numpy: guarded bodies first (some candidate within reach could
    come within their slack), then the exact ones, and the far ones summed to second order (fitness._hill_taylor)."""
    from swarm.planning.fitness import _hill_taylor
    from swarm.planning.soma_kernel import disc_terms

    rng = np.random.default_rng(seed)
    n, robot, reach, smooth, b = 30, 0.4, 0.3, 2.0, 1.5
    rel = rng.uniform(-6.0, 6.0, (n, 2))
    radii, heights = rng.uniform(0.1, 0.8, n), rng.uniform(0.5, 3.0, n)
    slack, weights, keeps = rng.uniform(0.1, 0.5, n), rng.uniform(0.1, 1.0, n), rng.random(n) < 0.5
    centres, contact, heights32, limit, weight, taylor, leaning = disc_terms(
        rel, radii, heights, slack, weights, keeps, robot, reach, smooth, b
    )
    gap = np.hypot(rel[:, 0], rel[:, 1]) - radii - robot
    guarded = np.flatnonzero(gap - slack < reach)
    far = np.flatnonzero(~(gap - slack < reach) & (gap > smooth))
    exact = np.concatenate([guarded, np.flatnonzero(~(gap - slack < reach) & ~(gap > smooth))])
    np.testing.assert_array_equal(centres, rel[exact].astype(np.float32))
    np.testing.assert_array_equal(contact, (radii + robot)[exact].astype(np.float32))
    np.testing.assert_array_equal(heights32, heights[exact].astype(np.float32))
    np.testing.assert_array_equal(limit, (radii + robot + slack)[guarded].astype(np.float32))
    np.testing.assert_array_equal(weight, weights[guarded].astype(np.float32))
    assert leaning == bool(keeps[guarded].any())
    w = -(rel[far, 0] + 1j * rel[far, 1])
    gradient, curvature, twist = _hill_taylor(w, (radii + robot)[far], heights[far], b)
    np.testing.assert_allclose(taylor, [gradient.real, gradient.imag, curvature, twist.real, twist.imag], rtol=1e-12)


def test_mismatched_body_arrays_are_refused_before_the_compiled_pass():
    with pytest.raises(ValueError, match="centres has 3 entries for 1 bodies"):
        MapTerms.relative_to(
            np.zeros(2), target=np.ones(2), centres=np.ones((3, 2)), radii=0.3, c=1.0, robot_radius=0.4, alpha=1.0,
            b=1.0,
        )  # fmt: skip
    with pytest.raises(ValueError, match="guard_weights has 2 entries for 3 bodies"):
        MapTerms.relative_to(
            np.zeros(2), target=np.ones(2), centres=np.ones((3, 2)), radii=np.ones(3), c=1.0, robot_radius=0.4,
            alpha=1.0, b=1.0, guard_weights=np.ones(2),
        )  # fmt: skip


def test_loading_the_kernel_does_not_import_scipy_and_scipy_imports_after_it():
    # numba's BLAS probe imported scipy.linalg (0.2 s of every agent's start); the kernel never calls BLAS
    probe = (
        "import sys; import swarm.planning.planners.soma as k; k.warm_up(); "
        "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith(('scipy.', 'numpy.f2py')))); "
        "import scipy.ndimage; print(scipy.ndimage.distance_transform_edt([[0, 1, 1]]).tolist())"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert out.stdout.splitlines() == ["[]", "[[0.0, 1.0, 2.0]]"], out
