"""The drawing core (swarm.recording.picture): one fixed view fitted to the bounds, y up; each body where its
frame says, in its colour; trails, headings, maps and lidar rays; the frames chosen with --every."""

import numpy as np
import pytest

from swarm.recording import entities
from swarm.recording.picture import (
    BACKGROUND,
    Frame,
    OccupancyPicture,
    Scene,
    Strip,
    View,
    draw_frames,
    selected_ticks,
)

SCENE = Scene(bounds=(-5.0, 0.0, 15.0, 10.0), robot_ids=("a", "b"), robot_radii=np.array([0.5, 0.5], np.float32))


def frame(tick, a, b, **fields):
    return Frame(
        tick=tick,
        robots=np.array([a, b], np.float32),
        headings=fields.pop("headings", np.full((2, 2), np.nan, np.float32)),
        targets=np.array([[12.0, 8.0]], np.float32),
        obstacles=np.array([[5.0, 5.0]], np.float32),
        obstacle_radii=np.array([1.0], np.float32),
        obstacle_detected=np.array([fields.pop("detected", False)]),
        **fields,
    )


def colour_at(image, view, point):
    column, row = np.floor(view.pixel(np.asarray(point))).astype(int)
    return tuple(int(c) for c in image[row, column])


def test_the_view_fits_the_bounds_y_up_with_even_sides():
    view = View((-5.0, 0.0, 15.0, 10.0), 401)
    assert view.shape == (200, 402)  # the longer side the size asked for, rounded up to even; the other in scale
    assert view.pixel(np.array([-5.0, 10.0])).tolist() == [0.0, 0.0]  # the top-left corner
    column, row = view.pixel(np.array([15.0, 0.0]))
    assert column == pytest.approx(401) and row == pytest.approx(200.5, abs=0.5)
    assert view.pixel(np.array([0.0, 9.0]))[1] < view.pixel(np.array([0.0, 1.0]))[1]  # y up


def test_each_robot_is_drawn_where_its_frame_says_in_its_colour():
    view = View(SCENE.bounds, 320)
    frames = [frame(0, (0.0, 1.0), (10.0, 9.0)), frame(1, (1.0, 2.0), (9.0, 8.0))]
    images = list(draw_frames(SCENE, frames, size=320))
    assert len(images) == 2 and images[0].shape == (*view.shape, 3) and images[0].dtype == np.uint8
    for image, f in zip(images, frames):
        for k, where in enumerate(f.robots):
            assert colour_at(image, view, where) == entities.robot_colour(k)[:3]
        assert colour_at(image, view, (5.0, 5.0)) == entities.Colour.OBSTACLE[:3]
        assert colour_at(image, view, (12.0, 8.0)) == entities.Colour.TARGET[:3]
    assert (images[0] != images[1]).any()


def test_trails_headings_detection_and_lidar_rays():
    view = View(SCENE.bounds, 320)
    east = np.array([[0.75, 0.0], [np.nan, np.nan]], np.float32)  # a's arrow points east; b has no heading
    rays = dict(scan_points=np.array([[3.5, 1.0]], np.float32), scan_owners=np.array([0]))
    frames = [frame(t, (t * 0.1, 1.0), (10.0, 9.0), headings=east, detected=t > 0, **rays) for t in range(20)]
    plain, with_rays = (
        list(draw_frames(SCENE, frames, size=320))[-1],
        list(draw_frames(SCENE, frames, size=320, lidar=True))[-1],
    )
    here = frames[-1].robots[0]
    assert colour_at(plain, view, (0.3, 1.0)) != BACKGROUND  # a's trail, under where a was at tick 3
    assert colour_at(plain, view, (here[0] + 0.6, 1.0)) == (20, 20, 20)  # its heading, off the body to the east
    assert colour_at(plain, view, (5.0, 5.0)) == entities.Colour.OBSTACLE_DETECTED[:3]
    assert colour_at(plain, view, (3.2, 1.0)) == BACKGROUND
    assert colour_at(with_rays, view, (3.2, 1.0)) != BACKGROUND  # the ray from a to its return at (3.5, 1)


def test_the_map_and_shapes_are_drawn():
    occupied = np.zeros((10, 20), bool)
    occupied[2, 4] = True  # the cell [-1, 0] x [2, 3] (origin -5, 0; 1 m cells; row 0 at the bottom)
    scene = Scene(SCENE.bounds, SCENE.robot_ids, SCENE.robot_radii, OccupancyPicture(occupied, (-5.0, 0.0), 1.0))
    wall = Strip(np.array([[10.0, 2.0], [14.0, 2.0]], np.float32), 0.2)
    image = next(draw_frames(scene, [frame(0, (0.0, 1.0), (10.0, 9.0), shapes=(wall,))], size=320))
    view = View(scene.bounds, 320)
    assert colour_at(image, view, (-0.5, 2.5)) == entities.Colour.MAP_FILL[:3]
    assert colour_at(image, view, (-1.5, 2.5)) == BACKGROUND
    assert colour_at(image, view, (12.0, 2.0)) == entities.Colour.OBSTACLE[:3]


def test_every_k_th_tick_and_the_last_one():
    assert selected_ticks(list(range(10)), 1) == list(range(10))
    assert selected_ticks(list(range(10)), 4) == [0, 4, 8, 9]
    assert selected_ticks(list(range(9)), 4) == [0, 4, 8]
    frames = [frame(t, (t * 0.5, 1.0), (10.0, 9.0)) for t in range(10)]
    assert len(list(draw_frames(SCENE, frames, every=4, size=64))) == 4


def test_a_robot_not_in_the_run_is_drawn_nowhere():
    image = next(draw_frames(SCENE, [frame(0, (np.nan, np.nan), (10.0, 9.0))], size=320))
    assert not (image == entities.robot_colour(0)[:3]).all(axis=2).any()
    assert (image == entities.robot_colour(1)[:3]).all(axis=2).any()
