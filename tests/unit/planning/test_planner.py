import dataclasses

import numpy as np
import pytest

from swarm.analysis.bench import run_bench
from swarm.contracts import Observation, RobotBody, Sensed
from swarm.core.episode import run_episode
from swarm.core.scenario import load_scenario
from swarm.core.seeding import robot_rng
from swarm.planning.planners import make_planner, planner_names
from swarm.planning.planners.soma import SomaParams
from tests.support.procs import SCENARIOS

BODY = RobotBody("r", radius=0.8, moving_step=0.3, dt=1.0, bounds=(-50, -50, 50, 50))


def planner(seed=0, **params):
    return make_planner(BODY, "soma", SomaParams(**params), robot_rng(seed, "r"))


def observation(tick, here=(0.0, 0.0), target=(10.0, 0.0), obstacles=()):
    ids = tuple(o[0] for o in obstacles)
    positions = np.array([o[1] for o in obstacles], dtype=float).reshape(-1, 2)
    radii = np.array([o[2] for o in obstacles], dtype=float)
    return Observation(
        tick, float(tick), "r", np.array(here, float), np.array(target, float), Sensed(ids, positions, radii)
    )


def test_registry_lists_soma():
    assert "soma" in planner_names()


def test_free_space_goes_straight_one_full_step():
    plan = planner().plan(observation(0))
    assert np.hypot(*plan.waypoint) == pytest.approx(0.3, abs=1e-3)
    assert plan.waypoint[0] == pytest.approx(0.3, abs=0.01)


def test_waypoint_within_one_moving_step_always():
    p = planner(seed=3)
    rng = np.random.default_rng(0)
    for tick in range(50):
        obstacles = [(f"o{k}", rng.uniform(-4, 4, 2), rng.uniform(0.2, 0.8)) for k in range(8)]
        plan = p.plan(observation(tick, obstacles=obstacles))
        assert np.hypot(*plan.waypoint) <= 0.3 + 1e-6


def test_uses_predicted_position_of_a_moving_obstacle():
    # an obstacle crossing from the south at 0.5 m/tick; after two sightings the planner knows its velocity
    p = planner()
    p.plan(observation(0, obstacles=[("x", (1.6, -3.0), 0.5)]))
    plan = p.plan(observation(1, obstacles=[("x", (1.6, -2.5), 0.5)]))
    predicted = np.array([1.6, -2.0])
    gap = np.hypot(*(plan.waypoint - predicted)) - 0.5 - 0.8
    assert gap >= 0.1 - 1e-4


def test_same_seed_same_plan():
    obstacles = [("a", (1.5, 0.4), 0.5), ("b", (1.0, -1.5), 0.4)]
    a = planner(seed=5).plan(observation(0, obstacles=obstacles))
    b = planner(seed=5).plan(observation(0, obstacles=obstacles))
    assert np.array_equal(a.waypoint, b.waypoint) and np.array_equal(a.population, b.population)


def test_paper_run_catches_the_target_without_collision():
    scenario = load_scenario(SCENARIOS / "paper.toml").with_overrides(moving_step=0.4)
    result = run_episode(scenario, seed=11)
    stats = result.stats["r0"]
    assert result.outcome == "caught"
    assert stats.collisions_obstacle == 0 and stats.min_clearance > 0
    assert stats.catch_tick <= 104  # the paper: 93-104 steps; the space-time optimum is 91
    assert {"1", "5", "6"} <= stats.detected and not {"8", "9"} & stats.detected


def test_trap_escape_gets_out_of_the_u():
    scenario = load_scenario(SCENARIOS / "trap.toml")
    escaped = run_episode(scenario, seed=0)
    assert escaped.outcome == "caught" and escaped.collisions_obstacle == 0

    no_escape = dataclasses.replace(
        scenario,
        max_ticks=300,
        robots=tuple(
            dataclasses.replace(r, planner_params=dataclasses.replace(r.planner_params, trap_gain=1.0, trap_lean=0.0))
            for r in scenario.robots
        ),
    )
    stuck = run_episode(no_escape, seed=0)
    assert stuck.outcome == "timeout"  # without the change of c the robot stays in the pocket


def test_bench_is_reproducible_and_parallel_equals_serial():
    scenario = load_scenario(SCENARIOS / "paper.toml").with_overrides(moving_step=0.4, max_ticks=200)
    serial = run_bench(scenario, 3, seed=100, jobs=1)
    parallel = run_bench(scenario, 3, seed=100, jobs=2)
    assert serial["per_run"] == parallel["per_run"]
    assert [r["seed"] for r in serial["per_run"]] == [100, 101, 102]
    for key in ("runs", "caught", "success_rate", "collisions", "steps", "min_clearance", "plan_ms", "per_run"):
        assert key in serial
    assert set(serial["steps"]) == {"min", "median", "max"} and set(serial["plan_ms"]) >= {"p50", "p99"}
    for record in serial["per_run"]:
        assert set(record) >= {"seed", "caught", "steps", "collisions", "min_clearance", "path_length", "detected"}


def test_different_seeds_give_different_trajectories():
    scenario = load_scenario(SCENARIOS / "paper.toml").with_overrides(moving_step=0.4, max_ticks=30)
    a = run_episode(scenario, seed=1, keep_trajectories=True).trajectories["r0"]
    b = run_episode(scenario, seed=2, keep_trajectories=True).trajectories["r0"]
    c = run_episode(scenario, seed=1, keep_trajectories=True).trajectories["r0"]
    assert np.array_equal(a, c) and not np.array_equal(a, b)


@pytest.mark.parametrize("name", ["circle-swap-8", "crossing", "pursuit"])
def test_swarm_scenarios_have_no_robot_robot_collision(name):
    result = run_episode(load_scenario(SCENARIOS / f"{name}.toml"), seed=3)
    assert result.caught
    assert result.collisions_robot == 0 and result.collisions_obstacle == 0
    assert result.min_clearance > 0


def test_a_robot_squeezed_between_peers_keeps_the_reach_of_a_held_up_peer():
    # seed 34: r3 held up at the centre keeps clear of r5's current body only; r5, squeezed toward r3 by r8, gave
    # up r3's reach while its guard of it was soft, and r3 moved into it (a contact of -0.088 m)
    result = run_episode(load_scenario(SCENARIOS / "circle-swap-16.toml"), seed=34)
    assert result.caught and result.collisions_robot == 0 and result.min_clearance > 0


def test_head_on_robots_both_keep_right_and_pass():
    text = """
bounds = [-20, -20, 20, 20]
max_ticks = 200
[robot_defaults]
radius = 0.5
sensor_range = 3.0
moving_step = 0.3
[[robots]]
id = "west"
start = [-8, 0]
target = "tw"
[[robots]]
id = "east"
start = [8, 0]
target = "te"
[[targets]]
id = "tw"
start = [8, 0]
[[targets]]
id = "te"
start = [-8, 0]
"""
    from swarm.core.scenario import parse_scenario

    result = run_episode(parse_scenario(text), seed=0, keep_trajectories=True)
    assert result.caught and result.collisions_robot == 0
    west, east = result.trajectories["west"], result.trajectories["east"]
    middle = int(np.argmin(np.hypot(*(west - east).T)))
    # heading east, keeping right means passing south (y < 0); the other robot passes north
    assert west[middle][1] < 0 < east[middle][1]


def test_every_soma_parameter_is_documented():
    from dataclasses import fields

    from swarm.planning.planners.soma import SomaParams

    reference = (SCENARIOS.parent / "docs" / "scenarios.md").read_text()
    missing = [f.name for f in fields(SomaParams) if f"| `{f.name}` |" not in reference]
    assert not missing, f"docs/scenarios.md has no row for {missing}"


def test_a_held_robot_takes_the_right_of_way_only_over_greater_ids_that_are_free_to_yield():
    from swarm.planning.tracking import Surroundings

    body = RobotBody("b", radius=0.5, moving_step=0.3, dt=1.0, bounds=(-50.0, -50.0, 50.0, 50.0))
    planner = make_planner(body, "soma", SomaParams(), robot_rng(0, "b"))
    here = np.zeros(2)
    positions = np.array([[0.0, 6.6], [1.5, 0.0], [-1.5, 0.0], [0.0, 5.0]])  # a rock by d (obstacles first); a, c, d
    known = Surroundings(
        ids=("rock", "robot:a", "robot:c", "robot:d"),
        positions=positions,
        velocities=np.zeros((4, 2)),
        radii=np.array([1.0, 0.5, 0.5, 0.5]),
        still=np.ones(4, dtype=bool),
        is_peer=np.array([False, True, True, True]),
    )
    reserve, weights = planner._peer_guards("b", here, known, positions, held=False)
    assert reserve.tolist() == [0.3, 0.3, 0.3]  # moving freely: keep clear of every peer's whole reach
    assert weights.tolist() == [1.0, 1.0, 1.0]  # a has the right of way over us, but nothing boxes us in: full
    reserve, weights = planner._peer_guards("b", here, known, positions, held=True)
    # held up: c yields (guard its body only); a does not yield to us; d is boxed in by the rock, cannot yield
    assert reserve.tolist() == [0.3, 0.0, 0.3]
    symmetric = make_planner(body, "soma", dataclasses.replace(SomaParams(), right_of_way=False), robot_rng(0, "b"))
    assert symmetric._peer_guards("b", here, known, positions, held=True)[0].tolist() == [0.3, 0.3, 0.3]


def test_the_guard_of_a_smaller_id_peers_reach_is_soft_only_while_boxed_in():
    from swarm.planning.tracking import Surroundings

    def peers_and(obstacles: list[tuple[float, float, float]]) -> Surroundings:
        """(x, y, radius) obstacles, then peers a (a smaller id than ours, b) and c beside us at the origin."""
        bodies = [*obstacles, (1.5, 0.0, 0.5), (-1.5, 0.0, 0.5)]
        return Surroundings(
            ids=(*(f"rock{k}" for k in range(len(obstacles))), "robot:a", "robot:c"),
            positions=np.array([(x, y) for x, y, _ in bodies]),
            velocities=np.zeros((len(bodies), 2)),
            radii=np.array([r for _, _, r in bodies]),
            still=np.ones(len(bodies), dtype=bool),
            is_peer=np.arange(len(bodies)) >= len(obstacles),
        )

    def weights(bounds: tuple[float, float, float, float], known: Surroundings) -> list[float]:
        body = RobotBody("b", radius=0.5, moving_step=0.3, dt=1.0, bounds=bounds)
        planner = make_planner(body, "soma", SomaParams(), robot_rng(0, "b"))
        return planner._peer_guards("b", np.zeros(2), known, known.positions, held=False)[1].tolist()

    open_arena = (-50.0, -50.0, 50.0, 50.0)
    # nothing boxes us in: a held-up a would guard only our body, so our guard of its reach is full
    assert weights(open_arena, peers_and([])) == [1.0, 1.0]
    # a rock 0.6 m from our surface (< 2 steps + margin): squeezed, we give way to a rather than to the rock, and
    # a, by the same rule, sees us boxed in and keeps reserving our reach even when held up
    assert weights(open_arena, peers_and([(0.0, -2.1, 1.0)])) == pytest.approx([0.1, 1.0])
    # a rock farther than that leaves room
    assert weights(open_arena, peers_and([(0.0, -2.3, 1.0)])) == [1.0, 1.0]
    # the arena's bounds box us in like an obstacle
    assert weights((-50.0, -0.9, 50.0, 50.0), peers_and([])) == pytest.approx([0.1, 1.0])


def test_foresight_raises_hills_along_where_a_moving_obstacle_is_going():
    """A body walking down at 0.5 m/tick from (5, 5): with foresight 4 the map rises where it will be in 2-4 ticks
    (on x = 5, y = 4 … 3) far more than where it came from (hills have long tails)."""
    ahead, behind = np.array([[5.0, 3.5]]), np.array([[5.0, 6.5]])
    values = {}
    for foresight in (0, 4):
        soma = planner(foresight=foresight)
        for tick, y in ((0, 5.5), (1, 5.0)):
            soma.plan(observation(tick, obstacles=[("walker", (5.0, y), 0.4)]))
        values[foresight] = (float(soma.map_values(ahead)[0]), float(soma.map_values(behind)[0]))
    rise_ahead, rise_behind = values[4][0] - values[0][0], values[4][1] - values[0][1]
    assert rise_ahead > 2 * rise_behind > 0, values
