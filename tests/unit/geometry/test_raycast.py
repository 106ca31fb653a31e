"""Lidar ray casting against an independent implementation (shapely), exact hand cases, noise and beam layout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.geometry.outline import Outline
from swarm.geometry.raycast import apply_noise, beam_angles, beam_layout, cast_rays, cast_scans, segments_of

shapely = pytest.importorskip("shapely")
from shapely.geometry import LineString, Point  # noqa: E402

NO_DISCS = (np.zeros((0, 2)), np.zeros(0))
NO_SEGMENTS = (np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0))
# a buffered point is a polygon inscribed in the circle: 512 pieces a quarter put it within 5e-6 r of the circle
QUARTER_SEGMENTS = 512
TOLERANCE = 1e-3
GRAZING = 1e-3  # a ray passing within this of a round surface may hit the circle and miss the polygon (or reverse)


def discs_only(origin, angles, max_range, centres, radii):
    return cast_rays(np.asarray(origin, float), np.asarray(angles, float), max_range, centres, radii, *NO_SEGMENTS)


def segments_only(origin, angles, max_range, starts, edges, half_thickness):
    return cast_rays(np.asarray(origin, float), np.asarray(angles, float), max_range, *NO_DISCS, starts, edges,
                     half_thickness)  # fmt: skip


def random_world(rng: np.random.Generator, origin: np.ndarray):
    """Discs, thick walls, thin segments (some axis-aligned) and one-point capsules around ``origin``, none
    containing it."""
    centres = origin + rng.uniform(-7, 7, (12, 2))
    radii = rng.uniform(0.1, 1.2, 12)
    starts = origin + rng.uniform(-7, 7, (30, 2))
    edges = rng.uniform(-3, 3, (30, 2))
    edges[10:15, 1] = 0.0  # horizontal
    edges[15:20, 0] = 0.0  # vertical
    edges[20:23] = 0.0  # one-point capsules: discs
    half = np.where(np.arange(30) < 10, rng.uniform(0.05, 0.4, 30), 0.0)
    half[20:23] = rng.uniform(0.1, 0.5, 3)
    keep_discs = np.hypot(*(centres - origin).T) - radii > 0.05
    core = [LineString([a, a + e]) if e.any() else Point(a) for a, e in zip(starts, edges)]
    keep_segments = np.array([g.distance(Point(origin)) for g in core]) - half > 0.05
    return (centres[keep_discs], radii[keep_discs], starts[keep_segments], edges[keep_segments], half[keep_segments])


def shapely_ranges(origin, angles, max_range, centres, radii, starts, edges, half):
    """First hit along each ray by shapely (the ray a LineString of length max_range), and which rays graze a round
    surface (where the polygonal circles may disagree with the true ones)."""
    cores = [Point(c) for c in centres] + [
        LineString([a, a + e]) if e.any() else Point(a) for a, e in zip(starts, edges)
    ]
    thickness = np.concatenate((radii, half))
    bodies = [g.buffer(t, quad_segs=QUARTER_SEGMENTS) if t > 0 else g for g, t in zip(cores, thickness)]
    here = Point(origin)
    expected = np.full(len(angles), np.inf)
    grazing = np.zeros(len(angles), bool)
    for b, angle in enumerate(angles):
        ray = LineString([origin, origin + max_range * np.array([math.cos(angle), math.sin(angle)])])
        for core, body, t in zip(cores, bodies, thickness):
            if t > 0 and abs(ray.distance(core) - t) < GRAZING:
                grazing[b] = True
            meeting = ray.intersection(body)
            if not meeting.is_empty:
                expected[b] = min(expected[b], here.distance(meeting))
    return expected, grazing


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_random_worlds_match_shapely(seed):
    rng = np.random.default_rng(seed)
    origin = rng.uniform(-20, 20, 2)
    world = random_world(rng, origin)
    # unsorted directions of any size, both sides of 0 and past 2π: the angular broad phase must wrap them
    angles = np.concatenate((beam_angles(0.3, 180, 2 * math.pi), rng.uniform(-10, 10, 120)))
    max_range = 6.0
    got = cast_rays(origin, angles, max_range, *world)
    expected, grazing = shapely_ranges(origin, angles, max_range, *world)
    assert got.dtype == np.float64 and got.shape == angles.shape
    assert grazing.mean() < 0.1  # the comparison covers most rays
    assert np.isfinite(expected[~grazing]).sum() > 50  # and most of them hit something
    np.testing.assert_array_equal(np.isinf(got[~grazing]), np.isinf(expected[~grazing]))
    hits = ~grazing & np.isfinite(expected)
    np.testing.assert_allclose(got[hits], expected[hits], rtol=0, atol=TOLERANCE)


def test_thin_segments_match_shapely_exactly():
    # no round surfaces: shapely's segment intersections are exact, so the agreement is to rounding
    rng = np.random.default_rng(5)
    starts = rng.uniform(-5, 5, (40, 2))
    edges = rng.uniform(-3, 3, (40, 2))
    edges[:15, rng.integers(0, 2)] = 0.0
    angles = rng.uniform(-math.pi, math.pi, 400)
    origin = np.array([0.05, -0.02])
    got = segments_only(origin, angles, 8.0, starts, edges, np.zeros(40))
    expected, _ = shapely_ranges(origin, angles, 8.0, *NO_DISCS, starts, edges, np.zeros(40))
    np.testing.assert_array_equal(np.isinf(got), np.isinf(expected))
    np.testing.assert_allclose(got[np.isfinite(got)], expected[np.isfinite(got)], rtol=0, atol=1e-9)


def test_disc_head_on_is_distance_minus_radius():
    got = discs_only([1.0, 2.0], [0.0, math.pi / 2, math.pi], 20.0, np.array([[6.0, 2.0]]), np.array([1.5]))
    assert got[0] == pytest.approx(3.5, abs=1e-12)
    assert np.isinf(got[1:]).all()  # perpendicular and away


def test_grazing_tangent_touches_the_disc():
    # disc at (5, 1), radius 1: the x axis is tangent at (5, 0); 1e-6 higher the ray misses
    centres, radii = np.array([[5.0, 1.0]]), np.array([1.0])
    assert discs_only([0.0, 0.0], [0.0], 10.0, centres, radii)[0] == pytest.approx(5.0, abs=1e-12)
    assert np.isinf(discs_only([0.0, -1e-6], [0.0], 10.0, centres, radii)[0])
    assert discs_only([0.0, 1e-6], [0.0], 10.0, centres, radii)[0] < 5.0


def test_ray_parallel_to_a_segment():
    starts, edges = np.array([[1.0, 1.0]]), np.array([[3.0, 0.0]])
    # beside it: a thin segment is never hit; a thick one is, on its side if the ray is within h of the axis
    assert np.isinf(segments_only([0.0, 0.0], [0.0], 10.0, starts, edges, [0.0])[0])
    assert np.isinf(segments_only([0.0, 0.0], [0.0], 10.0, starts, edges, [0.5])[0])
    assert segments_only([0.0, 0.6], [0.0], 10.0, starts, edges, [0.5])[0] == pytest.approx(1.0 - 0.3, abs=1e-12)
    # along its line: a thin segment at its near end, a thick one at its near cap
    assert segments_only([0.0, 1.0], [0.0], 10.0, starts, edges, [0.0])[0] == pytest.approx(1.0, abs=1e-12)
    assert segments_only([0.0, 1.0], [0.0], 10.0, starts, edges, [0.25])[0] == pytest.approx(0.75, abs=1e-12)
    assert segments_only([6.0, 1.0], [math.pi], 10.0, starts, edges, [0.0])[0] == pytest.approx(2.0, abs=1e-12)
    assert segments_only([6.0, 1.0], [math.pi], 10.0, starts, edges, [0.25])[0] == pytest.approx(1.75, abs=1e-12)


def test_segment_crossing_and_behind():
    starts, edges = np.array([[2.0, -1.0]]), np.array([[0.0, 2.0]])  # x = 2, y in [-1, 1]
    got = segments_only([0.0, 0.0], [0.0, math.pi, math.atan2(1.0, 2.0), math.atan2(1.01, 2.0)], 10.0, starts, edges,
                        [0.0])  # fmt: skip
    assert got[0] == pytest.approx(2.0, abs=1e-12)  # straight through
    assert np.isinf(got[1])  # behind the origin
    assert got[2] == pytest.approx(math.hypot(2.0, 1.0), abs=1e-12)  # through its endpoint
    assert np.isinf(got[3])  # just past it
    thick = segments_only([0.0, 0.0], [0.0, math.pi], 10.0, starts, edges, [0.3])
    assert thick[0] == pytest.approx(1.7, abs=1e-12)
    assert np.isinf(thick[1])


def test_origin_inside_a_body_reads_zero_everywhere():
    angles = beam_angles(0.0, 8, 2 * math.pi)
    assert (discs_only([0.2, 0.1], angles, 10.0, np.array([[0.0, 0.0]]), np.array([0.5])) == 0).all()
    capsule = (np.array([[-1.0, 0.0]]), np.array([[2.0, 0.0]]), np.array([0.2]))
    assert (segments_only([0.9, 0.15], angles, 10.0, *capsule) == 0).all()
    assert (segments_only([1.1, 0.0], angles, 10.0, *capsule) == 0).all()  # in its end cap
    assert (segments_only([0.5, 0.0], angles, 10.0, capsule[0], capsule[1], [0.0]) == 0).all()  # on a thin one


def test_beyond_max_range_is_inf():
    centres, radii = np.array([[10.0, 0.0], [0.0, 4.0]]), np.array([1.0, 1.0])
    got = discs_only([0.0, 0.0], [0.0, math.pi / 2], 8.0, centres, radii)
    assert np.isinf(got[0])  # the surface at 9 m: beyond 8 m
    assert got[1] == pytest.approx(3.0, abs=1e-12)
    assert discs_only([0.0, 0.0], [0.0], 9.0, centres, radii)[0] == pytest.approx(9.0, abs=1e-12)  # at the limit


def test_zero_length_thick_segment_is_a_disc():
    rng = np.random.default_rng(3)
    angles = rng.uniform(-math.pi, math.pi, 500)
    centres, radii = rng.uniform(-6, 6, (10, 2)), rng.uniform(0.2, 1.0, 10)
    as_discs = discs_only([0.0, 0.0], angles, 9.0, centres, radii)
    as_segments = segments_only([0.0, 0.0], angles, 9.0, centres, np.zeros((10, 2)), radii)
    assert np.isfinite(as_discs).sum() > 20
    np.testing.assert_allclose(as_segments, as_discs, rtol=0, atol=1e-12)


def test_nothing_to_hit():
    got = cast_rays(np.zeros(2), beam_angles(0.0, 4, 2 * math.pi), 5.0, *NO_DISCS, *NO_SEGMENTS)
    assert got.shape == (4,) and np.isinf(got).all()
    assert cast_rays(np.zeros(2), np.zeros(0), 5.0, *NO_DISCS, *NO_SEGMENTS).shape == (0,)


def test_segments_of_an_outline():
    box = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]])
    wall = np.array([[5.0, -1.0], [5.0, 1.0], [6.0, 2.0]])
    outline = Outline.of([box, wall], [True, False], [0.0, 0.1])
    starts, edges, half = segments_of(outline)
    assert starts.shape == (6, 2) and edges.shape == (6, 2)
    assert half.tolist() == [0.0, 0.0, 0.0, 0.0, 0.1, 0.1]
    got = segments_only([-1.0, 0.5], [0.0], 10.0, starts, edges, half)
    assert got[0] == pytest.approx(1.0, abs=1e-12)
    got = segments_only([3.0, 0.0], [0.0], 10.0, starts, edges, half)
    assert got[0] == pytest.approx(1.9, abs=1e-12)


def test_noise_is_deterministic_for_a_seed_and_float32():
    ranges = np.linspace(0.0, 12.0, 1000)
    ranges[::7] = np.inf
    first = apply_noise(ranges, np.random.default_rng(42), 0.05, 0.1, 10.0)
    second = apply_noise(ranges, np.random.default_rng(42), 0.05, 0.1, 10.0)
    assert first.dtype == np.float32 and first.shape == ranges.shape
    np.testing.assert_array_equal(first, second)
    finite = first[np.isfinite(first)]
    assert (finite >= 0).all() and (finite <= 10.0).all()
    assert np.isinf(first[::7]).all()  # no return stays no return


def test_noise_draws_a_fixed_count_whatever_is_hit():
    all_hits, no_hits = np.full(50, 3.0), np.full(50, np.inf)
    rng_a, rng_b = np.random.default_rng(1), np.random.default_rng(1)
    apply_noise(all_hits, rng_a, 0.1, 0.0, 10.0)
    apply_noise(no_hits, rng_b, 0.1, 0.0, 10.0)
    assert rng_a.bit_generator.state == rng_b.bit_generator.state
    reference = np.random.default_rng(1)
    reference.standard_normal(50)
    reference.random(50)
    assert rng_a.bit_generator.state == reference.bit_generator.state


def test_noiseless_draws_nothing():
    rng = np.random.default_rng(9)
    before = rng.bit_generator.state
    ranges = np.array([1.0, -0.0, 11.0, np.inf, 10.0])
    got = apply_noise(ranges, rng, 0.0, 0.0, 10.0)
    assert rng.bit_generator.state == before
    assert got.dtype == np.float32
    assert got.tolist() == [1.0, 0.0, math.inf, math.inf, 10.0]


def test_dropout_rate_and_noise_spread():
    beams = 100_000
    got = apply_noise(np.full(beams, 5.0), np.random.default_rng(0), 0.02, 0.05, 10.0)
    dropped = np.isinf(got).mean()
    assert abs(dropped - 0.05) < 4 * math.sqrt(0.05 * 0.95 / beams)  # 4 standard errors
    kept = got[np.isfinite(got)].astype(np.float64)
    assert kept.mean() == pytest.approx(5.0, abs=1e-3)
    assert kept.std() == pytest.approx(0.02, rel=0.02)


def test_noise_clips_negative_and_beyond_range():
    got = apply_noise(np.array([0.001, 9.999]), np.random.default_rng(0), 5.0, 0.0, 10.0)
    rng = np.random.default_rng(0)
    noisy = np.array([0.001, 9.999]) + 5.0 * rng.standard_normal(2)
    expected = np.where(noisy < 0, 0.0, np.where(noisy > 10.0, np.inf, noisy)).astype(np.float32)
    np.testing.assert_array_equal(got, expected)


def test_full_circle_layout_does_not_repeat_the_first_beam():
    angle_min, increment = beam_layout(360, 2 * math.pi)
    assert angle_min == -math.pi and increment == pytest.approx(math.radians(1.0), abs=1e-15)
    angles = beam_angles(0.5, 360, 2 * math.pi)
    assert angles.shape == (360,)
    assert angles[0] == pytest.approx(0.5 - math.pi, abs=1e-15)
    assert angles[-1] == pytest.approx(0.5 + math.pi - increment, abs=1e-12)
    wrapped = np.mod(angles - angles[0], 2 * math.pi)
    assert np.diff(np.sort(wrapped)).min() == pytest.approx(increment, abs=1e-12)  # no two beams the same


def test_sector_layout_includes_both_ends():
    fov = math.pi / 2
    angle_min, increment = beam_layout(91, fov)
    assert angle_min == -fov / 2 and increment == pytest.approx(math.radians(1.0), abs=1e-15)
    angles = beam_angles(1.0, 91, fov)
    assert angles[0] == pytest.approx(1.0 - fov / 2, abs=1e-15)
    assert angles[-1] == pytest.approx(1.0 + fov / 2, abs=1e-12)
    assert angles[45] == pytest.approx(1.0, abs=1e-12)  # the middle beam on the heading
    assert beam_layout(1, fov) == (0.0, 0.0)
    with pytest.raises(ValueError):
        beam_layout(0, fov)
    with pytest.raises(ValueError):
        beam_layout(10, 7.0)


# -- many robots in one pass -----------------------------------------------------------------------------------

LAYOUTS = [(360, 2 * math.pi), (91, math.pi / 2), (7, 1.0), (2, 2 * math.pi), (1, 0.3)]


def scans_one_by_one(origins, headings, angle_min, increment, beams, max_range, centres, radii, own, starts, edges,
                     half, mask=None):  # fmt: skip
    """What :func:`cast_scans` must equal: :func:`cast_rays` robot by robot, its own disc and the segments its mask
    leaves out removed from the bodies, its beams laid out as the world lays them."""
    scans = np.empty((len(origins), beams))
    for r in range(len(origins)):
        discs = np.arange(len(radii)) != own[r]
        segments = np.ones(len(half), bool) if mask is None else mask[r]
        angles = headings[r] + angle_min + np.arange(beams) * increment
        scans[r] = cast_rays(origins[r], angles, max_range, centres[discs], radii[discs], starts[segments],
                             edges[segments], half[segments])  # fmt: skip
    return scans


def robots_world(rng: np.random.Generator, robots: int):
    """``robots`` robots (discs of their own, the last ``robots`` discs) among discs, thick walls, thin segments and
    one-point capsules in a 30 m square; a few robots inside a disc, a wall, on a thin segment or in another robot."""
    obstacles = rng.uniform(0, 30, (40, 2))
    positions = rng.uniform(0, 30, (robots, 2))
    centres = np.vstack([obstacles, positions])
    radii = np.concatenate([rng.uniform(0.1, 1.0, 40), rng.uniform(0.15, 0.4, robots)])
    starts = rng.uniform(0, 30, (60, 2))
    edges = rng.uniform(-4, 4, (60, 2))
    edges[:10, 0] = 0.0  # vertical
    edges[10:20, 1] = 0.0  # horizontal
    edges[20:25] = 0.0  # one-point capsules
    half = np.where(np.arange(60) < 30, rng.uniform(0.02, 0.3, 60), 0.0)
    if robots >= 10:
        positions[0] = obstacles[0] + 0.5 * radii[0]  # inside a disc
        positions[1] = starts[30]  # on a thin segment (its end: exactly on it)
        positions[2] = starts[0] + [0.5 * half[0], 0.5 * edges[0, 1]]  # inside a wall
        positions[3] = positions[4] + [0.5 * radii[40 + 4], 0.0]  # inside another robot
        centres[40:] = positions
    return positions, rng.uniform(-4, 10, robots), centres, radii, 40 + np.arange(robots), starts, edges, half


def inside_a_body(origins, centres, radii, own, starts, edges, half) -> np.ndarray:
    """(R,) whether each robot's centre is inside (or on) a disc but its own or a capsule, measured directly."""
    disc_gap = np.hypot(*(centres[None] - origins[:, None]).transpose(2, 0, 1)) - radii
    disc_gap[np.arange(len(origins)), own] = np.inf
    along = np.einsum("rkd,kd->rk", origins[:, None] - starts, edges) / np.maximum((edges * edges).sum(1), 1e-300)
    closest = starts + np.clip(along, 0.0, 1.0)[..., None] * edges
    segment_gap = np.hypot(*(closest - origins[:, None]).transpose(2, 0, 1)) - half
    return (disc_gap <= 0).any(axis=1) | (segment_gap <= 0).any(axis=1)


@pytest.mark.parametrize("layout", LAYOUTS, ids=lambda layout: f"{layout[0]}beams")
@pytest.mark.parametrize("robots", [1, 2, 50])
@pytest.mark.parametrize("seed", [0, 1])
def test_cast_scans_equals_cast_rays_robot_by_robot_bit_for_bit(seed, robots, layout):
    rng = np.random.default_rng(seed)
    positions, headings, centres, radii, own, starts, edges, half = robots_world(rng, robots)
    beams, fov = layout
    angle_min, increment = beam_layout(beams, fov)
    world = (centres, radii, own, starts, edges, half)
    got = cast_scans(positions, headings, angle_min, increment, beams, 8.0, *world)
    expected = scans_one_by_one(positions, headings, angle_min, increment, beams, 8.0, *world)
    assert got.dtype == np.float64 and got.shape == (robots, beams)
    np.testing.assert_array_equal(got, expected)  # bit for bit, inf and 0 included
    inside = inside_a_body(positions, centres, radii, own, starts, edges, half)
    assert (got[inside] == 0).all() and (got[~inside] > 0).all()
    if robots == 50:
        assert inside[:4].all() and inside.sum() < 10
        assert np.isfinite(got[~inside]).mean() > 0.3  # the comparison is mostly of hits


@pytest.mark.parametrize("seed", [2, 3])
def test_cast_scans_with_a_segment_mask_equals_the_robots_own_segments(seed):
    rng = np.random.default_rng(seed)
    positions, headings, centres, radii, own, starts, edges, half = robots_world(rng, 30)
    mask = rng.random((30, len(half))) < 0.6
    angle_min, increment = beam_layout(120, 2 * math.pi)
    world = (centres, radii, own, starts, edges, half, mask)
    got = cast_scans(positions, headings, angle_min, increment, 120, 9.0, *world)
    np.testing.assert_array_equal(got, scans_one_by_one(positions, headings, angle_min, increment, 120, 9.0, *world))
    unmasked = cast_scans(positions, headings, angle_min, increment, 120, 9.0, *world[:-1])
    assert (unmasked[4:] <= got[4:]).all() and (unmasked[4:] < got[4:]).any()  # fewer segments: farther or no hits


def test_scans_of_one_pair_round_as_cast_rays_does():
    # one beam each and one short wall just ahead: every robot's scan is one (beam, body) pair, the case where
    # cast_rays' one-element complex product rounds without fused multiply-adds (while the batch has many pairs);
    # a wall, not a disc: a disc's frame is (±1, 0), where the two roundings agree
    rng = np.random.default_rng(4)
    robots = 200
    positions = rng.uniform(-50, 50, (robots, 2))
    headings = rng.uniform(-math.pi, math.pi, robots)
    ahead = positions + 2.0 * np.column_stack([np.cos(headings), np.sin(headings)])
    walls = (ahead - [0.1, 0.1], rng.uniform(0.1, 0.2, (robots, 2)), np.full(robots, 0.05))
    world = (positions, np.full(robots, 0.1), np.arange(robots), *walls)
    got = cast_scans(positions, headings, 0.0, 0.0, 1, 5.0, *world)
    assert np.isfinite(got).mean() > 0.9
    np.testing.assert_array_equal(got, scans_one_by_one(positions, headings, 0.0, 0.0, 1, 5.0, *world))


def test_a_robot_sees_its_own_disc_unless_it_is_left_out():
    centres, radii = np.array([[0.0, 0.0], [3.0, 0.0]]), np.array([0.3, 0.5])
    origins, headings = np.array([[0.0, 0.0], [0.0, 0.0]]), np.zeros(2)
    got = cast_scans(origins, headings, -math.pi, math.pi / 2, 4, 10.0, centres, radii, [0, -1], *NO_SEGMENTS)
    assert got[0].tolist() == [math.inf, math.inf, 2.5, math.inf]  # disc 0 left out: disc 1, due east
    assert (got[1] == 0).all()  # inside disc 0


def test_a_robot_without_a_heading_leaves_the_others_alone():
    rng = np.random.default_rng(6)
    positions, headings, centres, radii, own, starts, edges, half = robots_world(rng, 20)
    headings[7] = math.nan
    angle_min, increment = beam_layout(90, 2 * math.pi)
    world = (centres, radii, own, starts, edges, half)
    got = cast_scans(positions, headings, angle_min, increment, 90, 8.0, *world)
    np.testing.assert_array_equal(got, scans_one_by_one(positions, headings, angle_min, increment, 90, 8.0, *world))
    assert np.isinf(got[7]).all()


def test_cast_scans_of_nothing():
    angle_min, increment = beam_layout(8, 2 * math.pi)
    origins = np.array([[0.0, 0.0], [1.0, 1.0]])
    got = cast_scans(origins, [0.0, 1.0], angle_min, increment, 8, 5.0, *NO_DISCS, [-1, -1], *NO_SEGMENTS)
    assert got.shape == (2, 8) and np.isinf(got).all()
    far = cast_scans(origins, [0.0, 1.0], angle_min, increment, 8, 5.0, np.array([[50.0, 0.0]]), np.array([1.0]),
                     [-1, -1], *NO_SEGMENTS)  # fmt: skip
    assert np.isinf(far).all()
    assert cast_scans(np.zeros((0, 2)), np.zeros(0), angle_min, increment, 8, 5.0, *NO_DISCS, np.zeros(0, int),
                      *NO_SEGMENTS).shape == (0, 8)  # fmt: skip
    assert cast_scans(origins, [0.0, 1.0], 0.0, 0.0, 0, 5.0, *NO_DISCS, [-1, -1], *NO_SEGMENTS).shape == (2, 0)


def test_the_worlds_scans_equal_robot_by_robot_casts_with_their_noise_streams():
    """World._evaluate casts all lidars in one pass; each robot's readings (noise and dropout drawn from its own
    stream) must be what the world read when it cast robot by robot: cast_rays against the discs, the other robots,
    the shapes and the map segments near the robot, then apply_noise with that robot's generator."""
    from swarm.analysis.perf import lidar_world_toml
    from swarm.core.scenario import parse_scenario
    from swarm.core.seeding import robot_rng
    from swarm.core.simulation import World

    sensors = [
        ('sensor = { kind = "lidar", beams = 360 }', 10.0),
        ('sensor = { kind = "lidar", beams = 90, noise = 0.05, dropout = 0.2 }', 10.0),
        ('sensor = { kind = "lidar", beams = 61, fov = 120, noise = 0.02 }', 6.0),
        ('sensor = { kind = "lidar", beams = 360, dropout = 0.1 }', 6.0),
        ('sensor = { kind = "disc" }', 10.0),
    ]
    text = lidar_world_toml(15, 20, 10, seed=3)
    robots = text.split("[[robots]]")
    for k in range(1, len(robots)):
        line, reach = sensors[k % len(sensors)]
        robots[k] = robots[k].replace('sensor = { kind = "lidar", beams = 360 }', line)
        robots[k] = robots[k].replace("sensor_range = 10.0", f"sensor_range = {reach}")
    world = World(parse_scenario("seed = 11\n" + "[[robots]]".join(robots)))
    rngs = [robot_rng(world.scenario.seed, f"{rid}/lidar") for rid in world.robot_ids]
    walk = np.random.default_rng(0)
    for _ in range(3):
        lidars = [i for i in range(len(world.robot_ids)) if world.scenario.robots[i].sensor.is_lidar]
        assert sorted(world.scans) == lidars
        obstacles = world.obstacle_positions
        shapes = segments_of(world.shape_outline()[0])
        for i in lidars:
            sensor, reach = world.scenario.robots[i].sensor, float(world.sensor_ranges[i])
            others = np.arange(len(world.robot_ids)) != i
            near = world.map.segments[world.map.segments_near(world.robot_positions[i], reach)]
            angle_min, increment = beam_layout(sensor.beams, sensor.fov)
            angles = float(world.robot_headings[i]) + angle_min + np.arange(sensor.beams) * increment
            exact = cast_rays(world.robot_positions[i], angles, reach,
                              np.vstack([obstacles, world.robot_positions[others]]),
                              np.concatenate([world.obstacle_radii, world.robot_radii[others]]),
                              np.vstack([shapes[0], near[:, 0]]), np.vstack([shapes[1], near[:, 1] - near[:, 0]]),
                              np.concatenate([shapes[2], np.zeros(len(near))]))  # fmt: skip
            expected = apply_noise(exact, rngs[i], sensor.noise, sensor.dropout, reach)
            np.testing.assert_array_equal(world.scans[i], expected)
            if not (sensor.noise or sensor.dropout):  # one robot alone (draws nothing from its stream)
                np.testing.assert_array_equal(world._scan([i], obstacles, shapes)[i], expected)
        steps = walk.uniform(-0.2, 0.2, (len(world.robot_ids), 2))
        world.step({rid: world.robot_positions[k] + steps[k] for k, rid in enumerate(world.robot_ids)})
