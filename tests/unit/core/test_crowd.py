"""Reactive crowds (swarm.core.crowd): CrowdNav's circle crossing laid out as it does, members that avoid each other
under ORCA and the social force, that see robots only when told, goals, patrols and respawns, seeded by the run."""

import numpy as np
import pytest

import swarm
from swarm.core.crowd import Crowd, CrowdMotion, CrowdSpec
from swarm.core.scenario import ScenarioError, parse_scenario
from swarm.core.simulation import World
from tests.support.procs import SCENARIOS

ROBOT = """
[[robots]]
id = "r0"
start = [0.0, -9.0]
radius = 0.3
moving_step = 0.25
sensor_range = 5.0
"""


def _crowd(members, spec=None, robots=None, seed=0):
    spec = CrowdSpec() if spec is None else spec
    robots = np.zeros((0, 2)) if robots is None else robots
    return Crowd(spec, members, robots, np.full((len(robots), 2), np.nan), np.full(len(robots), 0.3),
                 np.random.default_rng(seed))  # fmt: skip


def _walk(crowd, ticks, dt=0.25):
    robots = np.zeros((0, 2))
    closest = np.inf
    for _ in range(ticks):
        crowd.step(robots, np.zeros_like(robots), np.full(len(robots), 0.3), dt)
        d = np.hypot(*(crowd.positions[:, None] - crowd.positions[None]).transpose(2, 0, 1))
        np.fill_diagonal(d, np.inf)
        closest = min(closest, float((d - crowd.radii[:, None] - crowd.radii[None]).min()))
    return closest


def test_the_circle_crossing_is_laid_out_as_crowdnav_does_and_by_the_seed():
    scenario = swarm.load(SCENARIOS / "crowdnav-circle.toml")
    assert [o.id for o in scenario.obstacles] == ["h0", "h1", "h2", "h3", "h4"]
    placed = {}
    for seed in (1000, 1000, 1001):
        crowd = World(scenario.with_overrides(seed=seed)).crowd
        starts, goals = crowd.positions, crowd.goals
        assert np.allclose(goals, -starts)  # each heads for the mirror of its start
        assert (np.abs(np.hypot(*starts.T) - 4.0) <= 0.5 * np.sqrt(2) + 1e-9).all()
        robot = np.array([[0.0, -4.0], [0.0, 4.0]])
        for point in np.vstack([starts, goals]):
            assert (np.hypot(*(robot - point).T) >= 0.3 + 0.3 + 0.2).all()
        placed.setdefault(seed, []).append(starts.copy())
    assert np.array_equal(*placed[1000]) and not np.allclose(placed[1000][0], placed[1001][0])


@pytest.mark.parametrize("model", ["orca", "social_force"])
def test_members_cross_the_circle_without_touching_and_stop_at_their_goals(model):
    spec = CrowdSpec(model=model, humans=6)  # random angles, as CrowdNav's (a perfectly even ring jams ORCA)
    crowd = _crowd([(0.3, CrowdMotion((0.0, 0.0), speed=1.0, placed=True))] * 6, spec, seed=3)
    closest = _walk(crowd, 160)
    assert closest > -0.02, closest  # ORCA keeps them apart; the social force nearly so
    assert crowd.stopped.all()  # each reached its goal (a stopped one may still be nudged by the others)


@pytest.mark.parametrize(("sees", "apart"), [(True, True), (False, False)])
def test_members_avoid_a_robot_only_when_they_see_robots(sees, apart):
    crowd = _crowd([(0.3, CrowdMotion((0.0, -3.0), goal=(0.0, 3.0), speed=1.0))], CrowdSpec(sees_robots=sees),
                   robots=np.zeros((1, 2)))  # fmt: skip
    gaps = []
    for _ in range(40):
        crowd.step(np.zeros((1, 2)), np.zeros((1, 2)), np.array([0.3]), 0.25)
        gaps.append(float(np.hypot(*crowd.positions[0]) - 0.6))
    assert (min(gaps) > -0.02) == apart, min(gaps)


def test_a_patrol_loops_new_goal_walks_back_and_respawn_starts_again():
    patrol = CrowdMotion((0.0, 0.0), patrol=((2.0, 0.0), (2.0, 2.0), (0.0, 0.0)), speed=1.0, at_goal="patrol")
    back = CrowdMotion((10.0, 0.0), goal=(12.0, 0.0), speed=1.0, at_goal="new_goal")
    again = CrowdMotion((20.0, 0.0), goal=(22.0, 0.0), speed=1.0, at_goal="respawn")
    crowd = _crowd([(0.3, patrol), (0.3, back), (0.3, again)])
    seen_goals, xs = set(), []
    for _ in range(120):
        crowd.step(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0), 0.25)
        seen_goals.add(tuple(crowd.goals[0]))
        xs.append(crowd.positions[1:, 0].copy())
    assert seen_goals == {(2.0, 0.0), (2.0, 2.0), (0.0, 0.0)}
    xs = np.array(xs)
    assert xs[:, 0].max() > 11.6 and xs[-40:, 0].min() < 10.5  # there and back
    assert (np.diff(xs[:, 1]) < -1.0).any()  # jumped back to its start


def test_a_crowd_run_repeats_by_its_seed_and_differs_by_another():
    scenario = swarm.load(SCENARIOS / "crowdnav-circle.toml")
    first, again, other = (swarm.run(scenario, seed=s) for s in (1003, 1003, 1004))
    assert np.array_equal(first.trajectories["robot"], again.trajectories["robot"])
    assert not np.array_equal(first.trajectories["robot"], other.trajectories["robot"])


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ('[crowd]\nmodel = "boids"\n', "crowd.model: expected one of 'orca', 'social_force'"),
        ("[crowd]\nhumans = -1\n", "crowd.humans: must be >= 0"),
        ("[crowd]\nspeeds = 1\n", "crowd.speeds: unknown key"),
        ('[[obstacles]]\nid = "o"\nstart = [1, 1]\nradius = 0.3\nmotion = { type = "crowd" }\n', "give a goal"),
        (
            '[[obstacles]]\nid = "o"\nstart = [1, 1]\nradius = 0.3\n'
            'motion = { type = "crowd", patrol = [[2, 2]], at_goal = "stop" }\n',
            "a patrol walks its points in a loop",
        ),
        (
            '[[obstacles]]\nid = "o"\nstart = [1, 1]\nradius = 0.3\n'
            'motion = { type = "crowd", goal = "mirror", at_goal = "dance" }\n',
            "at_goal: expected 'stop', 'new_goal' or 'respawn'",
        ),
        ('[[targets]]\nid = "t"\nstart = [1, 1]\nmotion = { type = "crowd", goal = "mirror" }\n', "obstacles only"),
        ('[crowd]\nhumans = 1\n[[obstacles]]\nid = "h0"\nstart = [5, 5]\nradius = 1.0\n', "h0"),
    ],
)
def test_bad_crowds_are_one_line_naming_the_key(text, says):
    head = "bounds = [-10.0, -10.0, 10.0, 10.0]\n"
    with pytest.raises(ScenarioError, match=None) as raised:
        parse_scenario(head + text + ROBOT)
    assert says in str(raised.value) and "\n" not in str(raised.value), str(raised.value)


def test_the_bench_reports_crowdnavs_measures():
    rows = swarm.bench(SCENARIOS / "crowdnav-circle.toml", runs=4, planner="greedy")
    summary = rows.summary
    assert len(rows) == 4 and summary["success"] + summary["collision"] + summary["timeout"] == pytest.approx(1.0)
    assert 0.0 <= summary["discomfort_frequency"] <= 1.0
    clean = [r for r in rows if r["caught"] and r["collisions"] == 0]
    if clean:
        assert summary["time_to_goal"]["mean"] == pytest.approx(np.mean([r["steps"] * 0.25 for r in clean]))
