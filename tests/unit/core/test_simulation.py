import numpy as np
import pytest

from swarm.core.scenario import parse_scenario
from swarm.core.simulation import World

BASE = """
bounds = [0, 0, 40, 40]
max_ticks = 50
[robot_defaults]
radius = 0.5
sensor_range = 2.0
moving_step = 1.0
[[robots]]
id = "a"
start = [5, 5]
[[robots]]
id = "b"
start = [5, 9]
target = "t"
[[targets]]
id = "t"
start = [30, 5]
[[obstacles]]
id = "rock"
start = [8, 5]
radius = 1.0
"""


def world(extra: str = "") -> World:
    return World(parse_scenario(BASE + extra))


def test_moves_are_clipped_to_the_moving_step_and_bounds():
    w = world()
    w.step({"a": np.array([5.0, 100.0]), "b": np.array([-50.0, 9.0])})
    np.testing.assert_allclose(w.robot_positions[0], [5.0, 6.0])  # 1 m toward the waypoint
    np.testing.assert_allclose(w.robot_positions[1], [4.0, 9.0])
    for _ in range(10):
        w.step({"a": np.array([5.0, 6.0]), "b": np.array([-50.0, 9.0])})
    np.testing.assert_allclose(w.robot_positions[1], [0.5, 9.0])  # stopped by the bound, centre = xmin + radius
    assert w.stats["b"].path_length == pytest.approx(4.5)


def test_no_command_holds_and_counts_a_miss():
    w = world()
    events = w.step({"a": None, "b": np.array([5.0, 9.0])})
    np.testing.assert_allclose(w.robot_positions[0], [5.0, 5.0])
    assert w.stats["a"].missed_ticks == 1 and w.stats["b"].missed_ticks == 0
    assert any(e.kind == "hold" and e.robot == "a" for e in events)
    w.step({"a": np.array([np.nan, 1.0]), "b": None})
    assert w.stats["a"].missed_ticks == 2  # a non-finite waypoint is no command


def test_obstacle_collision_is_one_event_per_contact():
    w = world()
    assert w.stats["a"].min_clearance_obstacle == pytest.approx(1.5)
    w.step({"a": np.array([6.0, 5.0]), "b": None})  # gap 2 - 1.5 = 0.5
    assert w.stats["a"].collisions_obstacle == 0
    w.step({"a": np.array([7.0, 5.0]), "b": None})  # centres 1 m apart, radii sum 1.5: overlap
    w.step({"a": np.array([7.0, 5.0]), "b": None})  # still overlapping: same contact
    assert w.stats["a"].collisions_obstacle == 1
    assert w.stats["a"].min_clearance_obstacle == pytest.approx(-0.5)
    w.step({"a": np.array([5.0, 5.0]), "b": None})
    w.step({"a": np.array([7.0, 5.0]), "b": None})  # a second contact
    assert w.stats["a"].collisions_obstacle == 2


def test_robot_robot_collision_counts_for_both():
    w = world()
    w.step({"a": np.array([5.0, 6.0]), "b": np.array([5.0, 8.0])})  # 2 m apart, radii 0.5 each
    assert w.stats["a"].collisions_robot == 0
    w.step({"a": np.array([5.0, 7.0]), "b": np.array([5.0, 7.5])})  # 0.5 m apart
    assert w.stats["a"].collisions_robot == 1 and w.stats["b"].collisions_robot == 1
    assert [e.kind for e in w.events].count("collision") == 1  # one event for the pair


def test_detection_is_surface_within_sensor_range():
    w = world()
    # robot a at (5,5), rock surface at 7: 2.0 m from a's centre = sensor range -> detected
    assert w.observe("a").obstacles.ids == ("rock",)
    # robot b at (5,9): distance to rock centre 5, surface 4 > 2
    assert w.observe("b").obstacles.ids == ()
    # peers: b's surface is 4 - 0.5 = 3.5 from a's centre > 2
    assert w.observe("a").peers.ids == ()
    w.step({"a": np.array([5.0, 6.0]), "b": np.array([5.0, 8.0])})
    assert w.observe("a").peers.ids == ("b",)
    assert w.stats["a"].detected == {"rock"}


def test_catch_and_end_rule():
    w = World(
        parse_scenario(
            BASE.replace('[[targets]]\nid = "t"\nstart = [30, 5]', '[[targets]]\nid = "t"\nstart = [6.5, 5]')
        )
    )
    w.step({"a": np.array([6.0, 5.0]), "b": None})  # 0.5 from the target = radius: caught
    assert w.stats["a"].caught and w.stats["a"].catch_tick == 1
    assert w.done and w.outcome == "caught"
    assert w.stats["b"].status == "done"  # b shared the target
    with pytest.raises(RuntimeError):
        w.step({})


def test_timeout():
    w = World(parse_scenario(BASE.replace("max_ticks = 50", "max_ticks = 2")))
    w.step({})
    w.step({})
    assert w.outcome == "timeout"


def test_obstacles_move_with_time_and_observations_are_copies():
    text = BASE.replace("radius = 1.0\n", 'radius = 1.0\nmotion = { type = "linear", velocity = [0.0, 1.0] }\n')
    w = World(parse_scenario(text))
    obs = w.observe("a")
    obs.position[0] = 999.0  # a planner cannot corrupt ground truth
    w.step({})
    np.testing.assert_allclose(w.obstacle_positions[0], [8.0, 6.0])
    np.testing.assert_allclose(w.robot_positions[0], [5.0, 5.0])
    for _ in range(600):  # beyond one sampling chunk
        if w.done:
            break
        w.step({})
    assert w.tick == 50


def test_lost_robot_stops_but_stays_an_obstacle():
    w = world()
    w.step({})
    w.remove_robot("b")  # between two steps, as the world process does when an agent dies
    events = w.step({"a": np.array([5.0, 6.0]), "b": np.array([5.0, 0.0])})
    np.testing.assert_allclose(w.robot_positions[1], [5.0, 9.0])
    assert w.stats["b"].status == "lost"
    assert [(e.kind, e.robot) for e in events if e.kind == "lost"] == [("lost", "b")]  # reported once, with that step
    assert not [e for e in w.step({}) if e.kind == "lost"]


def test_a_lost_robot_keeps_the_run_open_for_its_agent_and_an_absent_one_does_not():
    w = world()
    w.remove_robot("a", "absent")
    w.remove_robot("b", "lost")
    assert not w.active.any() and not w.done and w.outcome is None  # b's agent may still rejoin
    assert w.awaiting_rejoin and not w.any_finished
    w.rejoin_robot("b")
    assert w.active.tolist() == [False, True] and w.stats["b"].status == "active"
    w.remove_robot("b", "absent")
    assert w.outcome == "incomplete"  # nobody can come back: the run is over


def test_fleeing_target_runs_from_the_nearest_robot_and_stays_inside():
    text = BASE.replace(
        '[[targets]]\nid = "t"\nstart = [30, 5]',
        '[[targets]]\nid = "t"\nstart = [7, 5]\nmotion = { type = "flee", speed = 0.5, keep_off = 1.0 }',
    )
    w = World(parse_scenario(text))
    w.step({"a": None, "b": None})
    np.testing.assert_allclose(w.target_positions[0], [7.5, 5.0])  # straight away from a at (5, 5)
    for _ in range(100):
        if w.done:
            break
        w.step({})
    assert w.target_positions[0][0] <= 40 - 1.0 + 1e-9


def test_random_walk_is_seeded_bounded_and_slow():
    from swarm.core.motion import RandomWalkMotion

    walk = RandomWalkMotion((0.0, 0.0), speed=0.2, seed=7, turn=0.5, area=(-3.0, -3.0, 3.0, 3.0))
    again = RandomWalkMotion((0.0, 0.0), speed=0.2, seed=7, turn=0.5, area=(-3.0, -3.0, 3.0, 3.0))
    other = RandomWalkMotion((0.0, 0.0), speed=0.2, seed=8, turn=0.5, area=(-3.0, -3.0, 3.0, 3.0))
    t = np.arange(0.0, 500.0, 0.5)
    path = walk.positions(t)
    np.testing.assert_array_equal(path, again.positions(t))
    assert not np.array_equal(path, other.positions(t))
    assert (np.abs(path) <= 3.0 + 1e-9).all()
    assert np.hypot(*np.diff(path, axis=0).T).max() <= 0.2 * 0.5 + 1e-9
    np.testing.assert_allclose(walk.position(123.0), path[246])  # any t, any order: the same answer


def test_contacts_between_ticks_are_counted_tunnelling_through_a_wall_or_a_robot():
    """Continuous collision checking: both ends of each tick are clear, the moves in between are not."""
    fast = BASE.replace("moving_step = 1.0", "moving_step = 2.5")
    w = World(
        parse_scenario(
            fast + '[[obstacles]]\nid = "wall"\nshape = "wall"\npoints = [[6.5, 0], [6.5, 4]]\nthickness = 0.1\n'
        )
    )
    w.step({"a": np.array([5.0, 3.0]), "b": None})
    assert w.stats["a"].collisions_obstacle == 0 and w.clearance_now[0] == pytest.approx(0.95)
    w.step({"a": np.array([7.5, 3.0]), "b": None})  # across the wall in one tick
    assert w.clearance_now[0] == pytest.approx(0.45)  # clear at this tick, as at the last
    assert w.stats["a"].collisions_obstacle == 1
    assert [(e.other, e.detail) for e in w.events if e.kind == "collision"] == [("wall", "depth 0.550 m")]
    assert w.stats["a"].min_clearance_obstacle == pytest.approx(-0.55)
    # a and b swap places through each other in one tick: 2 m apart before and after, one contact
    w = World(parse_scenario(fast))
    w.step({"a": np.array([5.0, 6.0]), "b": np.array([5.0, 8.0])})
    w.step({"a": np.array([5.0, 8.0]), "b": np.array([5.0, 6.0])})
    assert w.stats["a"].collisions_robot == 1 and w.stats["b"].collisions_robot == 1
    assert w.stats["a"].min_clearance_robot == pytest.approx(-1.0)
