"""Occupancy maps (ROS map_server files): parsing, orientation, pixel formats, the exact surface, the distance field
against exact distances, the bucket index against brute force, the one-line errors, and the shipped maps."""

from __future__ import annotations

import dataclasses
import io
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from swarm.geometry.grid_map import DISTANCE_ERROR, OVERSHOOT, SAMPLE_ERROR, OccupancyMap
from swarm.geometry.map_files import MapError, load_occupancy_map, parse_map_yaml, parse_occupancy_map

shapely = pytest.importorskip("shapely")
from shapely.geometry import LineString, MultiLineString, Point, box  # noqa: E402
from shapely.ops import unary_union  # noqa: E402

ROOT = Path(__file__).resolve().parents[3]
MAPS = ROOT / "scenarios" / "maps"
BAD = sorted((ROOT / "tests" / "bad_maps").glob("*.yaml"))

YAML = """\
image: map.{suffix}
resolution: {resolution}
origin: [{x}, {y}, 0.0]
negate: {negate}
occupied_thresh: 0.65
free_thresh: 0.196
{extra}
"""


def encode(pixels: np.ndarray, mode: str | None = None, fmt: str = "PNG") -> bytes:
    stream = io.BytesIO()
    Image.fromarray(pixels, mode).save(stream, fmt)
    return stream.getvalue()


def from_image(
    data: bytes,
    *,
    suffix: str = "png",
    resolution: float = 1.0,
    origin: tuple[float, float] = (0.0, 0.0),
    negate: int = 0,
    extra: str = "",
    unknown: str = "occupied",
) -> OccupancyMap:
    text = YAML.format(suffix=suffix, resolution=resolution, x=origin[0], y=origin[1], negate=negate, extra=extra)
    return parse_occupancy_map(text, lambda name: io.BytesIO(data), "test.yaml", unknown=unknown)


def grey(rows: list[list[int]]) -> np.ndarray:
    return np.array(rows, dtype=np.uint8)


def exact_signed_distance(occupancy: OccupancyMap, points: np.ndarray) -> np.ndarray:
    """Brute force: the distance to the nearest of all segments, negative inside an occupied cell."""
    a = occupancy.segments[:, 0]
    e = occupancy.segments[:, 1] - a
    offset = points[:, None, :] - a[None]
    t = np.clip((offset * e[None]).sum(-1) / (e * e).sum(-1)[None], 0.0, 1.0)
    gap = offset - t[..., None] * e[None]
    distance = np.hypot(gap[..., 0], gap[..., 1]).min(axis=1)
    height, width = occupancy.occupied.shape
    cell = np.floor((points - np.asarray(occupancy.origin)) / occupancy.resolution).astype(int)
    on_map = (cell[:, 0] >= 0) & (cell[:, 0] < width) & (cell[:, 1] >= 0) & (cell[:, 1] < height)
    inside = np.zeros(len(points), dtype=bool)
    inside[on_map] = occupancy.occupied[cell[on_map, 1], cell[on_map, 0]]
    return np.where(inside, -distance, distance)


def random_map(rng: np.random.Generator, resolution: float = 1.0, origin=(0.0, 0.0), size=(4, 30)) -> OccupancyMap:
    height, width = rng.integers(size[0], size[1], 2)
    density = rng.choice([0.03, 0.1, 0.3, 0.5, 0.8, 0.95])
    occupied = rng.random((height, width)) < density
    occupied[rng.integers(height), rng.integers(width)] = True  # never empty
    return OccupancyMap(occupied, resolution, origin)


def union_of_cells(occupancy: OccupancyMap):
    rows, columns = np.nonzero(occupancy.occupied)
    x0, y0, res = occupancy.origin[0], occupancy.origin[1], occupancy.resolution
    return unary_union(
        [box(x0 + c * res, y0 + r * res, x0 + (c + 1) * res, y0 + (r + 1) * res) for r, c in zip(rows, columns)]
    )


# -- orientation, resolution, origin ----------------------------------------------------------------------------------


def test_a_black_pixel_top_left_is_at_the_xmin_ymax_corner():
    pixels = np.full((2, 3), 255, np.uint8)
    pixels[0, 0] = 0  # the image's first row is the map's top
    occupancy = from_image(encode(pixels), resolution=0.5, origin=(1.0, 2.0))
    assert occupancy.bounds == (1.0, 2.0, 2.5, 3.0)
    assert occupancy.occupied.shape == (2, 3)
    assert occupancy.occupied.tolist() == [[False, False, False], [True, False, False]]  # row 0 = bottom
    # the cell [1, 1.5] × [2.5, 3]: its surface is 4 segments around it
    assert sorted(map(tuple, occupancy.segments.reshape(-1, 4).round(12).tolist())) == sorted(
        [(1.0, 2.5, 1.5, 2.5), (1.5, 2.5, 1.5, 3.0), (1.5, 3.0, 1.0, 3.0), (1.0, 3.0, 1.0, 2.5)]
    )
    assert occupancy.distance_at(np.array([[1.25, 2.75]]))[0] == pytest.approx(-0.25)
    assert occupancy.distance_at(np.array([[1.25, 2.1]]))[0] == pytest.approx(0.4)  # straight below the cell
    assert occupancy.distance_at(np.array([[2.25, 2.75]]))[0] == pytest.approx(0.75)  # straight right


def test_resolution_and_origin_scale_and_shift_everything():
    pixels = np.full((10, 20), 255, np.uint8)
    pixels[4:6, 8:10] = 0
    unit = from_image(encode(pixels))
    scaled = from_image(encode(pixels), resolution=0.05, origin=(-3.0, 7.5))
    assert scaled.bounds == pytest.approx((-3.0, 7.5, -2.0, 8.0))
    np.testing.assert_allclose(scaled.segments, unit.segments * 0.05 + np.array([-3.0, 7.5]), atol=1e-12)
    np.testing.assert_allclose(scaled.distance, unit.distance * 0.05, rtol=1e-6)
    points = np.random.default_rng(3).uniform([-2, -2], [22, 12], (200, 2))
    np.testing.assert_allclose(
        scaled.distance_at(points * 0.05 + [-3.0, 7.5]), unit.distance_at(points) * 0.05, rtol=1e-6, atol=1e-9
    )


def test_negate_swaps_black_and_white():
    pixels = grey([[0, 255], [255, 0]])
    normal = from_image(encode(pixels))
    negated = from_image(encode(pixels), negate=1)
    assert normal.occupied.tolist() == [[False, True], [True, False]]
    assert negated.occupied.tolist() == (~normal.occupied).tolist()


def test_thresholds_and_unknown_cells():
    # occ = (255 - v) / 255: 0 → 1.0 occupied; 89 → 0.651 occupied (> 0.65); 90 → 0.647 unknown; 205 (map_saver's
    # unknown) → 0.19608 unknown (> 0.196); 206 → 0.192 free; 255 → 0 free
    pixels = grey([[0, 89, 90, 205, 206, 255]])
    as_occupied = from_image(encode(pixels))
    as_free = from_image(encode(pixels), unknown="free")
    assert as_occupied.occupied[0].tolist() == [True, True, True, True, False, False]
    assert as_free.occupied[0].tolist() == [True, True, False, False, False, False]
    with pytest.raises(ValueError, match="unknown"):
        from_image(encode(pixels), unknown="maybe")


def test_mode_raw_reads_percentages():
    # raw: the value is the occupancy in percent; > 65 occupied, < 19.6 free, else (and > 100) unknown
    pixels = grey([[0, 19, 20, 65, 66, 100, 101, 255]])
    raw = from_image(encode(pixels), extra="mode: raw", unknown="free")
    assert raw.occupied[0].tolist() == [False, False, False, False, True, True, False, False]
    unknown_occupied = from_image(encode(pixels), extra="mode: raw")
    assert unknown_occupied.occupied[0].tolist() == [False, False, True, True, True, True, True, True]
    negated = from_image(encode(pixels), extra="mode: raw", unknown="free", negate=1)  # nav2: negate is not applied
    assert negated.occupied.tolist() == raw.occupied.tolist()


def test_mode_scale_thresholds_like_trinary_and_see_through_pixels_are_unknown():
    pixels = np.array(
        [[[0, 0, 0, 255], [0, 0, 0, 128], [255, 255, 255, 255], [255, 255, 255, 0], [120, 120, 120, 255]]]
    )
    scale = from_image(encode(pixels.astype(np.uint8), "RGBA"), extra="mode: scale", unknown="free")
    assert scale.occupied[0].tolist() == [True, False, False, False, False]
    scale = from_image(encode(pixels.astype(np.uint8), "RGBA"), extra="mode: scale")
    assert scale.occupied[0].tolist() == [True, True, False, True, True]


def test_png_pgm_rgb_rgba_palette_and_16_bit_images_agree():
    rng = np.random.default_rng(5)
    pixels = np.where(rng.random((12, 17)) < 0.3, 0, 255).astype(np.uint8)
    expected = from_image(encode(pixels)).occupied
    rgb = np.repeat(pixels[..., None], 3, axis=-1)
    variants = {
        "pgm": (encode(pixels, "L", "PPM"), "pgm"),
        "rgb": (encode(rgb, "RGB"), "png"),
        "rgba": (encode(np.dstack([rgb, np.full_like(pixels, 255)]), "RGBA"), "png"),
        "palette": (_palette_png(pixels), "png"),
        "grey-alpha": (encode(np.dstack([pixels, np.full_like(pixels, 255)]), "LA"), "png"),
        "16-bit png": (encode(pixels.astype(np.uint16) * 257), "png"),
        "16-bit pgm": (b"P5\n17 12\n65535\n" + (pixels.astype(">u2") * 257).tobytes(), "pgm"),
        "1-bit": (_bilevel_png(pixels), "png"),
    }
    for name, (data, suffix) in variants.items():
        assert from_image(data, suffix=suffix).occupied.tolist() == expected.tolist(), name


def _palette_png(pixels: np.ndarray) -> bytes:
    stream = io.BytesIO()
    Image.fromarray(pixels, "L").convert("P").save(stream, "PNG")
    return stream.getvalue()


def _bilevel_png(pixels: np.ndarray) -> bytes:
    stream = io.BytesIO()
    Image.fromarray(pixels, "L").convert("1", dither=Image.Dither.NONE).save(stream, "PNG")
    return stream.getvalue()


def test_colour_is_averaged_and_trinary_averages_alpha_in_like_map_server():
    # (255, 0, 0): mean 85, occ 0.667 → occupied; (0, 255, 255): mean 170, occ 0.333 → unknown
    rgb = np.array([[[255, 0, 0], [0, 255, 255], [255, 255, 255]]], np.uint8)
    assert from_image(encode(rgb, "RGB"), unknown="free").occupied[0].tolist() == [True, False, False]
    assert from_image(encode(rgb, "RGB")).occupied[0].tolist() == [True, True, False]
    # white but fully transparent: (255·3 + 0)/4 → occ 0.25, between the thresholds (map_server's quirk)
    rgba = np.array([[[255, 255, 255, 0], [255, 255, 255, 255]]], np.uint8)
    assert from_image(encode(rgba, "RGBA")).occupied[0].tolist() == [True, False]


def test_extra_keys_are_ignored_and_the_image_is_relative_to_the_yaml_file(tmp_path):
    (tmp_path / "maps" / "img").mkdir(parents=True)
    (tmp_path / "maps" / "img" / "m.png").write_bytes(encode(grey([[0, 255]])))
    text = YAML.format(suffix="png", resolution=0.1, x=0, y=0, negate=0, extra="frame_id: map\nmap_id: 7\nwidth: 2")
    (tmp_path / "maps" / "m.yaml").write_text(text.replace("map.png", "img/m.png"))
    occupancy = load_occupancy_map(tmp_path / "maps" / "m.yaml")
    assert occupancy.occupied.tolist() == [[True, False]]
    assert occupancy.source == str(tmp_path / "maps" / "m.yaml")
    absolute = tmp_path / "elsewhere.yaml"
    absolute.write_text(text.replace("map.png", str(tmp_path / "maps" / "img" / "m.png")))
    assert load_occupancy_map(str(absolute)).occupied.tolist() == [[True, False]]


def test_parse_map_yaml_reads_the_keys_without_an_image():
    spec = parse_map_yaml("image: a.pgm\nresolution: 0.1\norigin: [-1, 2.5, -0.0]\nnegate: true\n"
                          "occupied_thresh: 0.7\nfree_thresh: 0.2\nmode: scale\n")  # fmt: skip
    assert (spec.image, spec.resolution, spec.origin, spec.negate) == ("a.pgm", 0.1, (-1.0, 2.5), True)
    assert (spec.occupied_thresh, spec.free_thresh, spec.mode) == (0.7, 0.2, "scale")


def test_the_map_is_frozen_and_owns_its_arrays():
    occupied = np.zeros((3, 3), bool)
    occupied[1, 1] = True
    occupancy = OccupancyMap(occupied, 0.5)
    occupied[0, 0] = True  # the caller's array: not the map's
    assert occupancy.occupied.sum() == 1 and len(occupancy.segments) == 4
    with pytest.raises(dataclasses.FrozenInstanceError):
        occupancy.resolution = 1.0  # type: ignore[misc]
    for array in (occupancy.occupied, occupancy.distance, occupancy.segments):
        with pytest.raises(ValueError):
            array[0] = 0
    assert "3 × 3 cells" in repr(occupancy)


# -- the surface ------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cells", "count"),
    [
        ([(slice(2, 5), slice(1, 9))], 4),  # a rectangle: 4 maximal segments, not 22 cell edges
        ([(slice(0, 6), slice(0, 10))], 4),  # the whole map: its border is the surface (off-map is free)
        ([(slice(1, 6), slice(1, 8)), (slice(2, 4), slice(3, 6), False)], 8),  # a ring: outside and hole
        ([(slice(1, 5), slice(1, 3)), (slice(1, 3), slice(3, 7))], 6),  # an L
        ([(slice(1, 2), slice(1, 2)), (slice(2, 3), slice(2, 3))], 8),  # two cells touching at a corner
    ],
)
def test_merged_segment_counts(cells, count):
    occupied = np.zeros((6, 10), bool)
    for rows, columns, *value in cells:
        occupied[rows, columns] = value[0] if value else True
    assert len(OccupancyMap(occupied, 0.1).segments) == count


def test_segments_are_the_exact_surface_maximal_and_oriented():
    rng = np.random.default_rng(11)
    for _ in range(12):
        occupancy = random_map(rng, resolution=0.25, origin=tuple(rng.uniform(-5, 5, 2)))
        union = union_of_cells(occupancy)
        segments = occupancy.segments
        lengths = np.hypot(*(segments[:, 1] - segments[:, 0]).T)
        assert lengths.min() > 0
        assert lengths.sum() == pytest.approx(union.boundary.length, rel=1e-12)
        # the occupied side on the left: the signed area (Green) is the occupied area
        area = 0.5 * np.sum(segments[:, 0, 0] * segments[:, 1, 1] - segments[:, 1, 0] * segments[:, 0, 1])
        assert area == pytest.approx(union.area, rel=1e-12)
        assert area == pytest.approx(occupancy.occupied.sum() * 0.25**2, rel=1e-12)
        covered = MultiLineString([s.tolist() for s in segments])
        assert union.boundary.difference(covered.buffer(1e-9)).length < 1e-9
        assert covered.difference(union.boundary.buffer(1e-9)).length < 1e-9
        direction = (segments[:, 1] - segments[:, 0]) / lengths[:, None]
        left = np.stack([-direction[:, 1], direction[:, 0]], axis=1) * 0.01
        middle = segments.mean(axis=1)
        assert (exact_signed_distance(occupancy, middle + left) < 0).all()
        assert (exact_signed_distance(occupancy, middle - left) > 0).all()
        # maximal: no segment continues another in the same direction
        heads = {tuple(p) for p in np.round(np.hstack([segments[:, 0], direction]), 9).tolist()}
        tails = {tuple(p) for p in np.round(np.hstack([segments[:, 1], direction]), 9).tolist()}
        assert not heads & tails


# -- the distance field -----------------------------------------------------------------------------------------------


def test_distance_samples_are_exact_distances_to_a_square_within_the_stated_bound():
    rng = np.random.default_rng(21)
    worst = 0.0
    for _ in range(25):
        occupancy = random_map(rng, resolution=0.1, origin=tuple(rng.uniform(-3, 3, 2)))
        height, width = occupancy.occupied.shape
        rows, columns = np.mgrid[0:height, 0:width]
        centres = np.column_stack([columns.ravel() + 0.5, rows.ravel() + 0.5]) * 0.1 + np.asarray(occupancy.origin)
        exact = exact_signed_distance(occupancy, centres)
        sample = occupancy.distance.ravel().astype(float)
        assert (np.sign(sample) == np.sign(exact)).all()
        excess = (np.abs(sample) - np.abs(exact)) / 0.1
        assert excess.min() > -1e-5  # never less than the exact magnitude
        worst = max(worst, float(excess.max()))
    print(f"\nsample error: at most {worst:.3f} cell (bound {SAMPLE_ERROR:.3f})")
    assert worst <= SAMPLE_ERROR + 1e-5


def test_distance_at_against_exact_distances_on_random_points():
    rng = np.random.default_rng(22)
    over = under = 0.0
    for _ in range(60):
        resolution = float(rng.choice([0.05, 0.1, 1.0]))
        occupancy = random_map(rng, resolution=resolution, origin=tuple(rng.uniform(-3, 3, 2)))
        x0, y0, x1, y1 = occupancy.bounds
        points = np.column_stack([rng.uniform(x0, x1, 1500), rng.uniform(y0, y1, 1500)])
        exact = exact_signed_distance(occupancy, points)
        error = (occupancy.distance_at(points) - exact) / resolution
        free = exact >= 0
        assert np.abs(error).max() <= DISTANCE_ERROR + 1e-6  # proven
        # measured: in free space it over-states the clearance by at most OVERSHOOT cells (and, mirrored, inside)
        over = max(over, float(error[free].max(initial=0)), float(-error[~free].min(initial=0)))
        under = min(under, float(error[free].min(initial=0)))
    print(f"\ndistance_at: over-states a clearance by at most {over:.3f} cell, under-states by {-under:.3f}")
    assert over <= OVERSHOOT


def test_distance_at_is_exact_along_walls_and_zero_on_the_surface():
    occupied = np.zeros((20, 20), bool)
    occupied[5:15, 8:12] = True
    occupancy = OccupancyMap(occupied, 0.1)
    # straight across the wall's long sides and on its surface
    points = np.array([[0.3, 1.0], [0.55, 0.77], [0.8, 1.0], [1.2, 0.9], [1.5, 1.0], [0.9, 1.0]])
    np.testing.assert_allclose(occupancy.distance_at(points), [0.5, 0.25, 0.0, 0.0, 0.3, -0.1], atol=1e-6)


def test_distance_at_outside_the_grid():
    occupied = np.zeros((10, 10), bool)
    occupied[:, 0] = True  # a wall along the left edge
    occupancy = OccupancyMap(occupied, 0.1, (2.0, 3.0))
    points = np.array([[1.0, 3.5], [2.0 - 1e-9, 3.5], [-100.0, 3.5], [1.5, 2.0], [np.inf, 3.5], [np.nan, 0.0]])
    got = occupancy.distance_at(points)
    # straight across from the wall: exact; diagonally out: the hypot, up to the grid's error at the corner
    np.testing.assert_allclose(got[:3], [1.0, 0.0, 102.0], atol=1e-6)
    assert got[3] == pytest.approx(math.hypot(0.5, 1.0), abs=OVERSHOOT * 0.1)  # the wall's corner is the nearest
    assert got[4] == np.inf and np.isnan(got[5])
    assert occupancy.distance_at(np.zeros((0, 2))).shape == (0,)
    # anywhere outside: never more than the exact distance (+ the overshoot), at least 1/√2 of it
    rng = np.random.default_rng(8)
    for _ in range(10):
        occupancy = random_map(rng, resolution=0.1)
        x0, y0, x1, y1 = occupancy.bounds
        points = rng.uniform([x0 - 5, y0 - 5], [x1 + 5, y1 + 5], (2000, 2))
        points = points[(points[:, 0] < x0) | (points[:, 0] > x1) | (points[:, 1] < y0) | (points[:, 1] > y1)]
        got, exact = occupancy.distance_at(points), exact_signed_distance(occupancy, points)
        assert (got <= exact + OVERSHOOT * 0.1).all()
        assert (got >= exact / math.sqrt(2) - 0.1).all()


def test_maps_without_obstacles_and_full_maps():
    empty = OccupancyMap(np.zeros((4, 5), bool), 0.5)
    assert len(empty.segments) == 0 and not len(empty.segments_near((1.0, 1.0), 10.0))
    assert (empty.distance_at(np.array([[1.0, 1.0], [-9.0, 0.0]])) == np.inf).all()
    assert empty.swept_distance(np.array([[0.0, 0.0]]), np.array([[2.0, 2.0]]))[0] == np.inf
    full = OccupancyMap(np.ones((4, 5), bool), 0.5)
    assert len(full.segments) == 4
    assert full.distance_at(np.array([[1.25, 0.75]]))[0] == pytest.approx(-0.75)
    assert full.distance_at(np.array([[-1.0, 1.0]]))[0] == pytest.approx(1.0)


# -- swept distance ---------------------------------------------------------------------------------------------------


def test_swept_distance_catches_a_thin_wall_that_both_ends_miss():
    occupied = np.zeros((40, 40), bool)
    occupied[5:35, 20] = True  # one cell (5 cm) thick
    occupancy = OccupancyMap(occupied, 0.05)
    rng = np.random.default_rng(4)
    p0 = np.column_stack([rng.uniform(0.3, 0.9, 300), rng.uniform(0.5, 1.5, 300)])
    p1 = np.column_stack([rng.uniform(1.2, 1.9, 300), rng.uniform(0.5, 1.5, 300)])
    assert (occupancy.distance_at(p0) > 0.1).all() and (occupancy.distance_at(p1) > 0.1).all()
    swept = occupancy.swept_distance(p0, p1)
    assert (swept <= 0).all()
    # beside the wall, parallel to it: the closest approach, as the exact distance of the path says
    wall = box(1.0, 0.25, 1.05, 1.75)
    p0, p1 = np.array([[0.8, 0.0], [1.3, 2.0], [0.2, 0.2]]), np.array([[0.8, 2.0], [1.2, 0.0], [0.3, 0.3]])
    exact = [LineString([a, b]).distance(wall) for a, b in zip(p0, p1)]
    np.testing.assert_allclose(occupancy.swept_distance(p0, p1), exact, atol=OVERSHOOT * 0.05)
    # a path of no length is its point; none: empty; non-finite: its ends
    assert occupancy.swept_distance(p0[:1], p0[:1])[0] == pytest.approx(occupancy.distance_at(p0[:1])[0])
    assert occupancy.swept_distance(np.zeros((0, 2)), np.zeros((0, 2))).shape == (0,)
    assert np.isnan(occupancy.swept_distance(np.array([[np.nan, 0.0]]), np.array([[1.0, 1.0]]))[0])


# -- the bucket index -------------------------------------------------------------------------------------------------


def test_segments_near_never_misses_a_segment():
    rng = np.random.default_rng(31)
    maps = [random_map(rng, resolution=0.1, size=(100, 220)) for _ in range(2)]
    maps.append(random_map(rng, resolution=0.05, origin=(1.0e6, -2.0e6), size=(100, 200)))  # big coordinates
    for occupancy in maps:
        a = occupancy.segments[:, 0]
        e = occupancy.segments[:, 1] - a
        x0, y0, x1, y1 = occupancy.bounds
        for _ in range(150):
            center = rng.uniform([x0 - 3, y0 - 3], [x1 + 3, y1 + 3])
            radius = float(rng.choice([0.0, rng.uniform(0, 0.5), rng.uniform(0, 6)]))
            offset = center - a
            t = np.clip((offset * e).sum(1) / (e * e).sum(1), 0, 1)
            distance = np.hypot(*(offset - t[:, None] * e).T)
            within = set(np.flatnonzero(distance <= radius).tolist())
            near = occupancy.segments_near(center, radius)
            assert within <= set(near.tolist())
            assert (np.diff(near) > 0).all()  # increasing, each once
        # a segment exactly at the radius is found, from outside the map too
        edge = occupancy.segments[np.argmax(occupancy.segments[:, :, 0].max(axis=1))]
        center = np.array([edge[:, 0].max() + 2.0, edge[:, 1].mean()])
        assert np.any(np.all(occupancy.segments[occupancy.segments_near(center, 2.0)] == edge, axis=(1, 2)))
    occupancy = maps[0]
    assert len(occupancy.segments_near((1e9, 0.0), 5.0)) == 0
    assert len(occupancy.segments_near((np.nan, 0.0), 5.0)) == 0
    assert len(occupancy.segments_near((0.0, 0.0), np.inf)) == len(occupancy.segments)


def test_surface_near_is_the_surface_clipped_to_the_disc():
    rng = np.random.default_rng(41)
    occupancy = random_map(rng, resolution=0.1, size=(40, 60))
    boundary = union_of_cells(occupancy).boundary
    x0, y0, x1, y1 = occupancy.bounds
    for _ in range(20):
        center = rng.uniform([x0, y0], [x1, y1])
        radius = float(rng.uniform(0.2, 2.0))
        pieces = occupancy.surface_near(center, radius)
        ends = pieces.reshape(-1, 2)
        assert (np.hypot(*(ends - center).T) <= radius + 1e-9).all()
        disc = Point(center).buffer(radius, quad_segs=512)
        assert np.hypot(*(pieces[:, 1] - pieces[:, 0]).T).sum() == pytest.approx(
            boundary.intersection(disc).length, rel=2e-3, abs=1e-6
        )


# -- errors -----------------------------------------------------------------------------------------------------------


def expectation(path: Path) -> str:
    first = path.read_bytes().split(b"\n", 1)[0].decode()
    assert first.startswith("# expect: "), path
    return first[len("# expect: ") :]


def test_there_are_many_malformed_files():
    assert len(BAD) >= 40


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_malformed_map_gives_one_clear_line(path):
    with pytest.raises(MapError) as info:
        load_occupancy_map(path)
    message = str(info.value)
    assert "\n" not in message and "\r" not in message
    assert message.startswith(str(path) + ": ")
    assert expectation(path) in message
    assert info.value.__cause__ is None  # and no chained traceback:
    assert info.value.__context__ is None or info.value.__suppress_context__


def test_wrong_query_shapes_are_caller_bugs():
    occupancy = OccupancyMap(np.eye(3, dtype=bool), 1.0)
    assert occupancy.distance_at(np.array([0.5, 0.5])).shape == (1,)  # one point
    for bad in (np.zeros((4, 3)), np.zeros(4), np.zeros((2, 2, 2))):
        with pytest.raises(ValueError, match="coordinates"):
            occupancy.distance_at(bad)
    with pytest.raises(ValueError, match="same shape"):
        occupancy.swept_distance(np.zeros((2, 2)), np.zeros((3, 2)))


def test_importing_the_modules_does_not_import_scipy_pillow_or_yaml():
    code = (
        "import sys, swarm.geometry.grid_map, swarm.geometry.map_files; "
        "print(sorted({'scipy', 'PIL', 'yaml'} & set(sys.modules)))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.stdout.strip() == "[]", result.stdout + result.stderr


def test_missing_and_unreadable_yaml_files(tmp_path):
    for target in (tmp_path / "missing.yaml", tmp_path):
        with pytest.raises(MapError) as info:
            load_occupancy_map(target)
        assert str(info.value).startswith(f"{target}: cannot read (")
    huge = tmp_path / "huge.yaml"
    huge.write_bytes(b"#" * (2 << 20))
    with pytest.raises(MapError, match="too large for a map YAML file"):
        load_occupancy_map(huge)


# -- the shipped maps -------------------------------------------------------------------------------------------------


def test_the_warehouse_loads_fast():
    load_occupancy_map(MAPS / "maze.yaml")  # the imports (Pillow, scipy) are not the warehouse's
    start = time.perf_counter()
    warehouse = load_occupancy_map(MAPS / "warehouse.yaml")
    elapsed = time.perf_counter() - start
    print(f"\nwarehouse.yaml: {elapsed * 1e3:.0f} ms, {len(warehouse.segments)} segments")
    assert elapsed < 5.0  # "well under a second" on a quiet machine; this only catches a disaster
    assert warehouse.occupied.shape == (1000, 1000) and warehouse.resolution == 0.05
    assert warehouse.bounds == (0.0, 0.0, 50.0, 50.0)
    with Image.open(MAPS / "warehouse.png") as image:
        assert image.mode == "L" and image.size == (1000, 1000)
    # every aisle connects to every other: one free region for a 0.5 m robot
    from scipy import ndimage

    _, count = ndimage.label(warehouse.distance > 0.25)
    assert count == 1
    assert len(warehouse.segments) < 200  # merged: a shelf is 4 segments


def test_the_maze_has_a_cul_de_sac_on_the_straight_line_to_the_goal():
    maze = load_occupancy_map(MAPS / "maze.yaml")
    assert (MAPS / "maze.pgm").read_bytes().startswith(b"P5\n288 288\n255\n")
    print(f"\nmaze.yaml: {len(maze.segments)} segments")
    start, goal = np.array([1.2, 1.2]), np.array([27.6, 27.6])
    radius = 0.3
    # reachable: start and goal in one free region for the robot
    from scipy import ndimage

    labels, _ = ndimage.label(maze.distance > radius)
    (start_column, start_row), (goal_column, goal_row) = np.floor(np.array([start, goal]) / maze.resolution).astype(int)
    assert labels[start_row, start_column] == labels[goal_row, goal_column] != 0
    # heading straight for the goal: clear up to the pocket's back wall at (17.6, 17.6), which blocks the line
    back = np.array([17.6, 17.6])
    assert maze.swept_distance(start[None], (back - 0.5)[None])[0] > radius
    assert maze.swept_distance(start[None], goal[None])[0] < 0
    # the U: walls north, east and south of the inside, open to the west (towards the start)
    inside = np.array([[16.5, 15.5]])
    reach = {"north": [16.5, 19.9], "east": [17.7, 15.5], "south": [16.5, 11.1], "west": [13.0, 15.5]}
    blocked = {side: maze.swept_distance(inside, np.array([end]))[0] < 0 for side, end in reach.items()}
    assert blocked == {"north": True, "east": True, "south": True, "west": False}
