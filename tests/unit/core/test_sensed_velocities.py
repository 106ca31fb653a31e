"""The world's own velocity of every sensed disc (issue 28, item 1): each body's move over the last tick / dt, as the
world made it — a scripted obstacle's motion, a pedestrian's step, a peer's last move — zero for still bodies and at
tick 0; carried by ``sense`` and ``state`` as the optional ``velocity``, and read back into ``Sensed.velocities``."""

import numpy as np

from swarm.core.scenario import parse_scenario
from swarm.core.simulation import World
from swarm.protocol.codec import decode, encode
from swarm.protocol.convert import observation_from_sense, sense_from_observation, state_from_world
from swarm.protocol.messages import Body, Sense, State
from swarm.protocol.sense_codec import SenseEncoder

SCENARIO = """
bounds = [0, 0, 40, 40]
max_ticks = 50
dt = 0.5
[robot_defaults]
radius = 0.5
sensor_range = 30.0
moving_step = 1.0
[[robots]]
id = "a"
start = [5, 5]
[[robots]]
id = "b"
start = [5, 9]
[[robots]]
id = "c"
start = [9, 9]
[[obstacles]]
id = "rock"
start = [8, 5]
radius = 1.0
[[obstacles]]
id = "drift"
start = [12, 12]
radius = 0.5
motion = { type = "linear", velocity = [0.5, -0.25] }
[[obstacles]]
id = "patrol"
start = [20, 20]
radius = 0.5
motion = { type = "waypoints", points = [[20, 20], [20, 30]], speed = 2.0, loop = true }
"""

CROWD = """
[[obstacles]]
id = "walker"
start = [15, 5]
radius = 0.3
motion = { type = "crowd", goal = [30, 5] }
"""


def _velocities(observation):
    return dict(zip(observation.obstacles.ids, observation.obstacles.velocities.tolist())), dict(
        zip(observation.peers.ids, observation.peers.velocities.tolist())
    )


def test_a_moving_obstacles_sensed_velocity_is_its_scripted_move_per_tick_and_a_still_ones_zero():
    w = World(parse_scenario(SCENARIO))
    dt = w.scenario.dt
    obstacles, _ = _velocities(w.observe("a"))
    assert obstacles == {"rock": [0.0, 0.0], "drift": [0.0, 0.0], "patrol": [0.0, 0.0]}  # tick 0: no move yet
    for _ in range(12):  # past the patrol's turn at its far end (10 m at 2 m/s)
        w.step({})
        obstacles, _ = _velocities(w.observe("a"))
        assert obstacles["rock"] == [0.0, 0.0]
        for k, oid in enumerate(w.obstacle_ids[1:], start=1):
            then, now = w.scenario.obstacles[k].motion.positions(np.array([w.time - dt, w.time]))
            np.testing.assert_allclose(obstacles[oid], (now - then) / dt, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(obstacles["drift"], [0.5, -0.25], rtol=1e-9)


def test_a_peers_sensed_velocity_is_its_last_move_over_dt_and_a_holding_ones_zero():
    w = World(parse_scenario(SCENARIO))
    dt = w.scenario.dt
    _, peers = _velocities(w.observe("a"))
    assert peers == {"b": [0.0, 0.0], "c": [0.0, 0.0]}
    for waypoint in ([5.0, 20.0], [9.0, 9.4], [0.0, 0.0]):
        before = w.robot_positions.copy()
        w.step({"b": np.array(waypoint)})  # c holds: no command
        _, peers = _velocities(w.observe("a"))
        assert peers["b"] == ((w.robot_positions[1] - before[1]) / dt).tolist()
        assert peers["c"] == [0.0, 0.0]
        np.testing.assert_array_equal(w.robot_velocities, (w.robot_positions - before) / dt)


def test_a_pedestrians_sensed_velocity_is_its_step_of_the_crowd():
    w = World(parse_scenario(SCENARIO + CROWD))
    k = w.obstacle_ids.index("walker")
    for _ in range(5):
        before = w.obstacle_positions[k].copy()
        w.step({})
        obstacles, _ = _velocities(w.observe("a"))
        expected = (w.obstacle_positions[k] - before) / w.scenario.dt
        assert obstacles["walker"] == expected.tolist() and np.hypot(*expected) > 0


def test_the_velocities_ride_on_sense_and_state_and_come_back_and_older_worlds_give_none():
    w = World(parse_scenario(SCENARIO))
    w.step({"b": np.array([5.0, 20.0]), "c": np.array([20.0, 9.0])})
    w.step({"b": np.array([5.0, 20.0]), "c": np.array([20.0, 9.0])})
    views = w.views()
    wire = SenseEncoder(w.robot_ids, [None] * 3, w.obstacle_ids).encode(views, [0], 1.0)[0]
    observation = views.observation(0)
    assert wire == encode(sense_from_observation(observation, target_id=None, deadline=1.0))
    sense = decode(wire, Sense)
    assert {b.id: b.velocity for b in sense.peers} == {"b": (0.0, 2.0), "c": (2.0, 0.0)}
    back = observation_from_sense(sense)
    np.testing.assert_array_equal(back.peers.velocities, observation.peers.velocities)
    np.testing.assert_array_equal(back.obstacles.velocities, observation.obstacles.velocities)
    state = decode(encode(state_from_world(w, w.events)), State)
    assert [r.velocity for r in state.robots] == [(0.0, 0.0), (0.0, 2.0), (2.0, 0.0)]
    assert [o.velocity for o in state.obstacles] == [tuple(u) for u in w.obstacle_velocities.tolist()]
    old = Sense(**{f: getattr(sense, f) for f in Sense.__struct_fields__ if f != "peers"},
                peers=[Body(id=b.id, position=b.position, radius=b.radius) for b in sense.peers])  # fmt: skip
    assert observation_from_sense(old).peers.velocities is None
