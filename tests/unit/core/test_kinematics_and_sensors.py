"""Worlds beyond the paper's (issue 15): steering robots, velocity commands, lidars, fields of view, map files —
in the world itself, on the wire, and in the shipped scenarios."""

import math

import numpy as np
import pytest

from swarm.contracts import VelocityCommand
from swarm.core.episode import run_episode
from swarm.core.scenario import load_scenario, parse_scenario
from swarm.core.simulation import World
from swarm.ids import MAP_ID
from swarm.protocol.codec import ProtocolError, decode, encode
from swarm.protocol.convert import command, observation_from_sense, sense_from_observation
from swarm.protocol.messages import Cmd, Sense
from tests.support.procs import ROOT

SCENARIOS = ROOT / "scenarios"


def one_robot(robot: str = "", extra: str = "", top: str = "", target=(9.0, 1.0), start=(1.0, 1.0)) -> World:
    text = f"""
{top}
bounds = [0, 0, 10, 10]
max_ticks = 200
[[robots]]
id = "r"
start = [{start[0]}, {start[1]}]
radius = 0.3
sensor_range = 4
moving_step = 0.3
{robot}
[[targets]]
id = "t"
start = [{target[0]}, {target[1]}]
{extra}
"""
    return World(parse_scenario(text))


# -- kinematics ------------------------------------------------------------------------------------------------


def test_a_unicycle_turns_in_place_toward_a_waypoint_behind_it_then_drives_within_its_limits():
    world = one_robot('kinematics = { kind = "unicycle", max_angular_speed = 45, max_acceleration = 0.1 }')
    headings, positions = [], []
    for _ in range(30):
        world.step({"r": np.array([0.5, 1.0])})  # due west, behind the robot facing east
        headings.append(world.robot_headings[0])
        positions.append(world.robot_positions[0].copy())
    turns = np.abs(np.diff(np.unwrap([0.0, *headings])))
    assert turns.max() <= math.radians(45) + 1e-12  # the turn-rate limit, per tick of 1 s
    assert np.allclose(positions[0], [1.0, 1.0])  # the first tick only turns
    speeds = np.hypot(*np.diff(np.vstack([[1.0, 1.0], positions]), axis=0).T)
    assert speeds.max() <= 0.3 + 1e-12
    assert np.all(np.diff(speeds) <= 0.1 * 1.05)  # the acceleration limit (chords: a little under the arcs)
    assert np.hypot(*(positions[-1] - [0.5, 1.0])) < 0.05


def test_a_velocity_command_drives_the_exact_arc():
    world = one_robot('kinematics = { kind = "unicycle" }')
    world.step({"r": VelocityCommand(0.2, 0.1)})
    radius = 0.2 / 0.1
    assert np.allclose(world.robot_positions[0], [1 + radius * math.sin(0.1), 1 + radius * (1 - math.cos(0.1))])
    assert world.robot_headings[0] == pytest.approx(0.1)
    world.step({"r": VelocityCommand(5.0, 0.0)})  # beyond the top speed: clipped to one moving step
    assert np.hypot(*(world.robot_positions[0] - [1.0, 1.0])) < 0.2 + 0.3 + 1e-9


def test_an_ackermann_car_never_turns_tighter_than_its_lock():
    world = one_robot('kinematics = { kind = "ackermann", wheelbase = 0.5, max_steering = 30 }', start=(5.0, 5.0))
    previous = (world.robot_positions[0].copy(), world.robot_headings[0])
    for _ in range(40):
        world.step({"r": np.array([5.0, 6.0])})  # straight to its left: the tightest arc, circled
        here, heading = world.robot_positions[0].copy(), world.robot_headings[0]
        moved = np.hypot(*(here - previous[0]))
        turned = abs(math.remainder(heading - previous[1], 2 * math.pi))
        # the chord is a little shorter than the arc (by v·dt·|ω·dt|/8 at most)
        assert turned <= moved * math.tan(math.radians(30)) / 0.5 * 1.01 + 1e-9
        previous = (here, heading)


def test_a_holonomic_robot_heads_where_it_moved_and_a_velocity_command_moves_it_too():
    world = one_robot()
    world.step({"r": np.array([1.0, 2.0])})
    assert world.robot_headings[0] == pytest.approx(math.pi / 2)
    world.step({"r": np.array(world.robot_positions[0])})  # no move: the heading stays
    assert world.robot_headings[0] == pytest.approx(math.pi / 2)
    world.step({"r": VelocityCommand(0.3, 0.0)})
    assert np.allclose(world.robot_positions[0], [1.0, 1.6])


def test_actuation_noise_is_seeded_and_a_noiseless_robot_is_not_noisy():
    robot = 'kinematics = { kind = "unicycle", speed_noise = 0.2, turn_noise = 5 }'
    paths = []
    for _ in range(2):
        world = one_robot(robot)
        for _ in range(10):
            world.step({"r": np.array([5.0, 5.0])})
        paths.append(world.robot_positions[0].copy())
    assert np.array_equal(paths[0], paths[1])
    quiet = one_robot('kinematics = { kind = "unicycle" }')
    for _ in range(10):
        quiet.step({"r": np.array([5.0, 5.0])})
    assert not np.array_equal(paths[0], quiet.robot_positions[0])


# -- sensors ---------------------------------------------------------------------------------------------------


def test_a_lidar_sees_a_disc_at_its_exact_distance_and_nothing_else_is_sent():
    world = one_robot(
        'sensor = { kind = "lidar", beams = 360 }',
        '[[obstacles]]\nid = "o"\nstart = [3, 1]\nradius = 0.5\n',
    )
    observation = world.observe("r")
    assert observation.scan is not None and len(observation.scan.ranges) == 360
    assert observation.scan.ranges.dtype == np.float32
    ahead = round((0.0 - observation.scan.angle_min) / observation.scan.angle_increment)
    assert observation.scan.ranges[ahead] == pytest.approx(2.0 - 0.5, abs=1e-6)
    behind = 0  # -180°: toward the bounds, nothing within 4 m
    assert math.isinf(observation.scan.ranges[behind])
    assert not len(observation.obstacles) and not len(observation.peers) and not len(observation.shapes)


def test_lidar_noise_and_dropout_are_seeded_per_robot():
    robot = 'sensor = { kind = "lidar", beams = 90, noise = 0.05, dropout = 0.2 }'
    extra = '[[obstacles]]\nid = "o"\nstart = [3, 1]\nradius = 2.5\n'
    first, second = one_robot(robot, extra).observe("r").scan, one_robot(robot, extra).observe("r").scan
    assert np.array_equal(first.ranges, second.ranges)
    exact = one_robot('sensor = { kind = "lidar", beams = 90 }', extra).observe("r").scan
    assert not np.array_equal(first.ranges, exact.ranges)
    assert np.isinf(first.ranges).sum() > np.isinf(exact.ranges).sum()  # some beams dropped


def test_a_disc_sensor_with_a_field_of_view_does_not_see_behind():
    extra = (
        '[[obstacles]]\nid = "ahead"\nstart = [3, 1]\nradius = 0.3\n'
        '[[obstacles]]\nid = "behind"\nstart = [0.0, 2.0]\nradius = 0.3\n'
    )
    blind = one_robot("sensor = { fov = 90 }", extra).observe("r")
    assert blind.obstacles.ids == ("ahead",)
    assert one_robot("", extra).observe("r").obstacles.ids == ("ahead", "behind")


# -- maps ------------------------------------------------------------------------------------------------------


def maze_world(robot: str = "") -> World:
    return World(
        parse_scenario(
            f"""
map = "{SCENARIOS / "maps" / "maze.yaml"}"
max_ticks = 50
[[robots]]
id = "r"
start = [1.2, 1.2]
radius = 0.3
sensor_range = 3
moving_step = 3.0
{robot}
"""
        )
    )


def test_a_map_is_one_body_sensed_as_its_surface_segments():
    world = maze_world()
    assert world.body_ids[-1] == MAP_ID and world.scenario.bounds == pytest.approx((0, 0, 28.8, 28.8))
    observation = world.observe("r")
    assert observation.shapes.ids and all(i.startswith("map.") for i in observation.shapes.ids)
    assert all(len(v) == 2 for v in observation.shapes.vertices)
    # to the outer walls' surface, within the distance field's error (0.31 cells of 0.1 m)
    assert world.clearance_now[0] == pytest.approx(1.2 - 0.2 - 0.3, abs=0.031)


def test_a_fast_robot_cannot_tunnel_through_a_map_wall():
    world = maze_world()
    world.step({"r": np.array([1.2, -1.0])})  # clipped to the bounds, through the outer wall's 0.2 m
    world.step({"r": np.array([1.2, 1.2])})
    hits = [e for e in world.stats["r"].__dict__.items() if e[0] == "collisions_obstacle"]
    assert hits[0][1] >= 1
    assert world.stats["r"].min_clearance < 0


def test_a_lidar_sees_the_map():
    observation = maze_world('sensor = { kind = "lidar", beams = 4 }').observe("r")
    # beams at -180°, -90°, 0°, 90°: west and south walls are 1.0 m from the centre (wall surfaces at 0.2 m)
    assert observation.scan.ranges[0] == pytest.approx(1.0, abs=1e-6)
    assert observation.scan.ranges[1] == pytest.approx(1.0, abs=1e-6)


# -- the wire --------------------------------------------------------------------------------------------------


def test_scans_and_headings_cross_the_wire_bit_for_bit():
    world = one_robot(
        'sensor = { kind = "lidar", beams = 360, noise = 0.01 }\nkinematics = { kind = "unicycle" }',
        '[[obstacles]]\nid = "o"\nstart = [3, 1]\nradius = 0.5\n',
    )
    world.step({"r": np.array([2.0, 2.0])})
    observation = world.observe("r")
    back = observation_from_sense(
        decode(encode(sense_from_observation(observation, target_id="t", deadline=1.0)), Sense)
    )
    assert back.heading == observation.heading
    assert np.array_equal(back.scan.ranges, observation.scan.ranges)
    assert (back.scan.angle_min, back.scan.angle_increment) == (
        observation.scan.angle_min,
        observation.scan.angle_increment,
    )


def test_a_velocity_command_on_the_wire_and_its_one_line_errors():
    cmd = decode(encode(command(3, None, "tok", velocity=(0.5, -0.25))), Cmd)
    assert (cmd.velocity.v, cmd.velocity.omega) == (0.5, -0.25)
    both = b'{"v": 1, "type": "cmd", "tick": 3, "token": "t", "waypoint": [1, 2], "velocity": {"v": 1, "omega": 0}}'
    neither = b'{"v": 1, "type": "cmd", "tick": 3, "token": "t"}'
    for payload in (both, neither):
        with pytest.raises(ProtocolError, match="exactly one of waypoint and velocity") as info:
            decode(payload, Cmd)
        assert "\n" not in str(info.value)
    with pytest.raises(ProtocolError):
        decode(b'{"v": 1, "type": "cmd", "tick": 3, "token": "t", "velocity": {"v": "fast", "omega": 0}}', Cmd)


def test_a_scan_with_nan_or_negative_ranges_is_refused():
    import base64

    world = one_robot('sensor = { kind = "lidar", beams = 4 }')
    message = sense_from_observation(world.observe("r"), target_id="t", deadline=1.0)
    for bad in (np.array([1, np.nan, 2, 3], "<f4"), np.array([1, -1, 2, 3], "<f4")):
        message.scan.ranges_f32 = base64.b64encode(bad.tobytes()).decode()
        with pytest.raises(ProtocolError, match="ranges_f32"):
            observation_from_sense(decode(encode(message), Sense))


# -- the shipped scenarios -------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["warehouse", "maze", "paper-lidar", "mixed"])
def test_soma_catches_in_every_new_scenario_without_a_collision(name):
    result = run_episode(load_scenario(SCENARIOS / f"{name}.toml"))
    assert result.caught
    assert result.collisions_obstacle == 0 and result.collisions_robot == 0
    assert result.min_clearance > 0
