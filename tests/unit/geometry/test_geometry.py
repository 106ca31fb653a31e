"""Distances to shapes against an independent implementation (shapely), and the shapes' scenario tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.core.scenario import ScenarioError, parse_scenario
from swarm.geometry.outline import Outline, closest_points, segments_cross, signed_distances

shapely = pytest.importorskip("shapely")
from shapely.geometry import LineString, Point, Polygon  # noqa: E402


def star_polygon(rng: np.random.Generator, k: int) -> np.ndarray:
    """A simple (star-shaped) polygon with k vertices around a random centre."""
    angles = np.sort(rng.uniform(0, 2 * np.pi, k))
    radii = rng.uniform(0.3, 2.0, k)
    centre = rng.uniform(-3, 3, 2)
    return centre + np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)


def test_signed_distances_and_closest_points_match_shapely():
    rng = np.random.default_rng(7)
    polygons = [star_polygon(rng, int(k)) for k in rng.integers(3, 12, 6)]
    walls = [np.cumsum(rng.uniform(-1.5, 1.5, (int(k), 2)), axis=0) for k in rng.integers(2, 6, 4)]
    thickness = rng.uniform(0.05, 0.4, len(walls))
    outline = Outline.of(
        polygons + walls, [True] * len(polygons) + [False] * len(walls), [0.0] * 6 + list(thickness / 2)
    )
    points = rng.uniform(-5, 5, (400, 2))
    got = signed_distances(points[:, 0], points[:, 1], outline)
    nearest = closest_points(points[:, 0], points[:, 1], outline)
    for j, vertices in enumerate(polygons):
        shape = Polygon(vertices)
        for n, p in enumerate(points):
            point = Point(p)
            expected = shape.exterior.distance(point) * (-1 if shape.contains(point) else 1)
            assert got[j, n] == pytest.approx(expected, abs=1e-9)
            assert shape.exterior.distance(Point(nearest[j, n])) < 1e-9
            assert math.dist(nearest[j, n], p) == pytest.approx(abs(expected), abs=1e-9)
    for w, vertices in enumerate(walls):
        j = len(polygons) + w
        line = LineString(vertices)
        for n, p in enumerate(points):
            expected = line.distance(Point(p)) - thickness[w] / 2
            assert got[j, n] == pytest.approx(expected, abs=1e-9)
            assert math.dist(nearest[j, n], p) == pytest.approx(abs(expected), abs=1e-9)


def test_float32_candidates_keep_their_dtype_and_precision():
    outline = Outline.of([np.array([[0, 0], [2, 0], [2, 1], [0, 1]])], [True], [0.0], dtype=np.float32)
    x = np.array([1.0, 3.0, 1.0], dtype=np.float32)
    y = np.array([0.5, 0.5, -0.25], dtype=np.float32)
    got = signed_distances(x, y, outline)
    assert got.dtype == np.float32
    assert got[0].tolist() == pytest.approx([-0.5, 1.0, 0.25], abs=1e-6)


def test_self_intersections_are_found():
    bowtie = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], dtype=float)
    assert segments_cross(bowtie, closed=True) is not None
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    assert segments_cross(square, closed=True) is None
    assert segments_cross(np.array([[0, 0], [2, 0], [2, 1], [1, -1]], dtype=float), closed=False) == (0, 2)


BASE = """
bounds = [0, 0, 10, 10]
[[robots]]
id = "a"
start = [1, 1]
radius = 0.25
sensor_range = 3
moving_step = 0.3
[[targets]]
id = "t"
start = [9, 9]
"""


def with_obstacle(table: str) -> str:
    return BASE + "[[obstacles]]\n" + table


def test_a_box_is_its_four_corners_turned_about_its_centre():
    scenario = parse_scenario(with_obstacle('id = "b"\nshape = "box"\nstart = [5, 5]\nsize = [2, 1]\nangle = 90'))
    (box,) = scenario.shapes
    assert not scenario.obstacles and box.closed and box.thickness == 0
    corners = box.vertices_at(np.array(box.motion.start), 0.0)
    assert sorted(map(tuple, np.round(corners, 9).tolist())) == [(4.5, 4.0), (4.5, 6.0), (5.5, 4.0), (5.5, 6.0)]
    assert box.equivalent_radius == pytest.approx(math.sqrt(2 / math.pi))


def test_a_moving_spinning_wall_turns_about_its_anchor():
    scenario = parse_scenario(
        with_obstacle(
            'id = "w"\nshape = "wall"\npoints = [[4, 5], [6, 5]]\nthickness = 0.1\nspin = 90\n'
            'motion = { type = "linear", velocity = [0.1, 0] }'
        )
    )
    (wall,) = scenario.shapes
    assert wall.moving and wall.motion.start == (5.0, 5.0)
    at_one = wall.vertices_at(wall.motion.position(1.0), 1.0)
    np.testing.assert_allclose(at_one, [[5.1, 4.0], [5.1, 6.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        (
            'id = "p"\nshape = "polygon"\npoints = [[1, 1], [2, 2]]',
            "obstacles[0].points: expected an array of at least 3",
        ),
        ('id = "p"\nshape = "polygon"\npoints = [[0, 0], [1, 1], [1, 0], [0, 1]]', "self-intersecting: edges 0 and 2"),
        ('id = "p"\nshape = "polygon"\npoints = [[0, 0], [1, 1], [2, 2]]', "no area"),
        ('id = "p"\nshape = "polygon"\npoints = [[0, 0], [1, nan], [2, 0]]', "obstacles[0].points[1][1]"),
        ('id = "w"\nshape = "wall"\npoints = [[3, 3], [3, 3]]\nthickness = 0.1', "a wall of zero length"),
        ('id = "w"\nshape = "wall"\npoints = [[3, 3], [4, 3]]\nthickness = 0', "obstacles[0].thickness: must be > 0"),
        ('id = "w"\nshape = "wall"\npoints = [[3, 3], [4, 3]]', "obstacles[0].thickness: missing"),
        ('id = "b"\nshape = "box"\nstart = [5, 5]\nsize = [0, 1]', "obstacles[0].size: width and height must be > 0"),
        ('id = "b"\nshape = "box"\nstart = [5, 5]', "obstacles[0].size: missing"),
        ('id = "b"\nshape = "hexagon"\nstart = [5, 5]', "obstacles[0].shape: unknown shape 'hexagon'"),
        ('id = "b"\nshape = "box"\nstart = [5, 5]\nsize = [1, 1]\nradius = 1', "obstacles[0].radius: unknown key"),
    ],
)
def test_bad_shapes_get_one_line_naming_the_field(table, message):
    with pytest.raises(ScenarioError) as error:
        parse_scenario(with_obstacle(table), source="x.toml")
    text = str(error.value)
    assert text.startswith("x.toml: ") and "\n" not in text
    assert message in text


def test_swept_distances_find_the_contact_between_ticks():
    from swarm.geometry.sweep import swept_disc_gaps, swept_shape_distances

    # a robot jumping across a thin wall: both ends clear, the path through it
    wall = Outline.of([np.array([[0.0, -1.0], [0.0, 1.0]])], [False], [0.05])
    p0, p1 = np.array([[-0.5, 0.0], [-0.5, 3.0]]), np.array([[0.5, 0.0], [0.5, 3.0]])
    ends = np.minimum(signed_distances(p0[:, 0], p0[:, 1], wall), signed_distances(p1[:, 0], p1[:, 1], wall))
    swept = swept_shape_distances(p0, p1, wall)
    assert ends[0].tolist() == pytest.approx([0.45, math.hypot(0.5, 2.0) - 0.05])
    assert swept[0].tolist() == pytest.approx([-0.05, 2.0 - 0.05])
    # two discs passing through each other head-on within one tick
    gaps = swept_disc_gaps(
        np.array([[-1.0, 0.0]]),
        np.array([[1.0, 0.0]]),
        np.array([0.2]),
        np.array([[1.0, 0.0]]),
        np.array([[-1.0, 0.0]]),
        np.array([0.3]),
    )
    assert gaps.tolist() == [[-0.5]]


def test_swept_shape_distances_match_shapely_on_random_paths():
    from swarm.geometry.sweep import swept_shape_distances

    rng = np.random.default_rng(3)
    polygons = [star_polygon(rng, int(k)) for k in rng.integers(3, 9, 4)]
    walls = [np.cumsum(rng.uniform(-1.5, 1.5, (int(k), 2)), axis=0) for k in rng.integers(2, 5, 3)]
    outline = Outline.of(polygons + walls, [True] * 4 + [False] * 3, [0.0] * 4 + [0.1] * 3)
    p0 = rng.uniform(-5, 5, (200, 2))
    p1 = p0 + rng.uniform(-1.5, 1.5, (200, 2))
    got = swept_shape_distances(p0, p1, outline)
    shapes = [Polygon(v) for v in polygons] + [LineString(v) for v in walls]
    for j, shape in enumerate(shapes):
        for n in range(len(p0)):
            path = LineString([p0[n], p1[n]])
            if j < 4:
                inside = shape.intersects(path) and (shape.contains(Point(p0[n])) or shape.contains(Point(p1[n])))
                expected = shape.exterior.distance(path)
                if inside:  # the path's deepest end
                    expected = min(
                        -shape.exterior.distance(Point(p)) for p in (p0[n], p1[n]) if shape.contains(Point(p))
                    )
                assert got[j, n] == pytest.approx(expected, abs=1e-9)
            else:
                assert got[j, n] == pytest.approx(shape.distance(path) - 0.1, abs=1e-9)


def test_a_point_level_with_a_vertex_of_an_edge_of_tiny_rise_is_outside():
    """A triangle edge rising 1e-308 over 10 m: the crossing test once computed 0 * inf there, and the point 10 m
    left of the triangle, level with that vertex, counted as inside (signed distance -10)."""
    from swarm.geometry.outline import Outline, pair_signed_distances, signed_distances

    outline = Outline.of([np.array([[0.0, 0.0], [10.0, 1e-308], [5.0, 5.0]])], [True], [0.0])
    x, y = np.array([-10.0, 5.0]), np.array([0.0, 1.0])
    assert signed_distances(x, y, outline)[0].tolist()[0] == 10.0
    assert signed_distances(x, y, outline)[0].tolist()[1] < 0  # inside, as it is
    assert (
        pair_signed_distances(x, y, outline, np.array([0, 0])).tolist() == signed_distances(x, y, outline)[0].tolist()
    )


def test_a_path_along_a_walls_own_line_beyond_its_end_never_crosses_it():
    """Moving straight on along a wall's line, starting past its end: the closest approach is the start's distance
    to that end. The crossing test once divided rounding noise by rounding noise there and found a crossing
    (distance 0: a contact with a wall never approached) in about 4 % of such paths."""
    from swarm.geometry.outline import Outline
    from swarm.geometry.sweep import swept_shape_distances

    rng = np.random.default_rng(0)
    for _ in range(400):
        a = rng.uniform(-10, 10, 2).round(int(rng.integers(1, 4)))
        e = rng.uniform(-5, 5, 2).round(int(rng.integers(1, 4)))
        if not np.hypot(*e) > 0.01:
            continue
        alpha = rng.choice([1.25, 1.5, 2.0, 3.0], 12)[:, None]
        p0 = a + alpha * e
        p1 = p0 + rng.choice([0.5, 1.0, 2.0], 12)[:, None] * e
        wall = Outline.of([np.array([a, a + e])], [False], [0.0])
        expected = (alpha[:, 0] - 1) * np.hypot(*e)
        assert np.allclose(swept_shape_distances(p0, p1, wall)[0], expected, rtol=1e-9, atol=1e-12), (a, e)


def test_points_level_with_a_vertex_are_inside_or_outside_as_shapely_says():
    """The crossing number must see each vertex at one height: origin + edge rounds (-5 + (0.2 - -5) is
    0.20000000000000018), and a point level with such a vertex once got the wrong parity (10 m outside a triangle,
    'inside' at depth 10; found by a review)."""
    triangle = Outline.of([np.array([[0.0, -5.0], [10.0, 0.2], [0.0, 5.0]])], [True], [0.0])
    assert signed_distances(np.array([-10.0, 3.0]), np.array([0.2, 0.2]), triangle)[0].tolist() == [10.0, -3.0]
    rng = np.random.default_rng(5)
    for _ in range(200):
        count = int(rng.integers(3, 8))
        angles = rng.uniform(0, 2 * np.pi) + 2 * np.pi * (np.arange(count) + rng.uniform(0, 0.5, count)) / count
        vertices = np.c_[rng.uniform(0.5, 9, count) * np.cos(angles), rng.uniform(0.5, 9, count) * np.sin(angles)]
        vertices = vertices.round(1)  # round numbers, as in scenario files
        polygon, outline = Polygon(vertices), Outline.of([vertices], [True], [0.0])
        if not polygon.is_valid:
            continue
        y = np.repeat(vertices[:, 1], 9)
        x = np.tile(np.linspace(-12, 12, 9), count)
        signed = signed_distances(x, y, outline)[0]
        for px, py, d in zip(x, y, signed):
            point = Point(px, py)
            if polygon.boundary.distance(point) > 1e-9:
                assert (d < 0) == polygon.contains(point), (vertices.tolist(), px, py, d)
