"""The baseline planners: registered, bounded by the moving step, and behaving as their textbooks say."""

import numpy as np
import pytest

from swarm.contracts import Observation, RobotBody, Sensed
from swarm.core.episode import run_episode
from swarm.core.scenario import load_scenario
from swarm.core.seeding import robot_rng
from swarm.planning.planners import make_planner, planner_class, planner_names
from tests.support.procs import SCENARIOS

BODY = RobotBody("r", radius=0.5, moving_step=0.3, dt=1.0, bounds=(-50, -50, 50, 50))


def test_all_four_are_registered():
    assert {"soma", "orca", "potential", "greedy"} <= set(planner_names())


@pytest.mark.parametrize("name", ["soma", "orca", "potential", "greedy"])
def test_every_planner_stays_within_one_moving_step(name):
    planner = make_planner(BODY, name, planner_class(name).params_type(), robot_rng(0, "r"))
    rng = np.random.default_rng(1)
    for tick in range(40):
        bodies = Sensed(
            tuple(f"o{k}" for k in range(5)),
            rng.uniform(-3, 3, (5, 2)) + [1.5 + 0.01 * tick, 0],
            rng.uniform(0.2, 0.6, 5),
        )
        plan = planner.plan(Observation(tick, float(tick), "r", np.zeros(2), np.array([10.0, 3.0]), bodies))
        assert np.hypot(*plan.waypoint) <= 0.3 + 1e-6


def with_planner(name, scenario="paper.toml"):
    return load_scenario(SCENARIOS / scenario).with_planner(name)


def test_greedy_is_the_floor_and_collides():
    greedy = run_episode(with_planner("greedy").with_overrides(moving_step=0.4), seed=0)
    soma = run_episode(load_scenario(SCENARIOS / "paper.toml").with_overrides(moving_step=0.4), seed=0)
    assert greedy.ticks <= soma.ticks and greedy.collisions_obstacle > 0


def test_potential_field_stalls_in_the_trap_where_soma_escapes():
    stalled = run_episode(with_planner("potential", "trap.toml"), seed=0)
    assert stalled.outcome == "timeout"
    assert run_episode(load_scenario(SCENARIOS / "trap.toml"), seed=0).outcome == "caught"


def test_the_potential_fields_forces_add_up_in_order_whatever_the_cpu():
    """Not a BLAS product (its kernel, picked for the CPU, fuses and orders the products its own way: the same seed
    gave other trajectories on another machine): each component is the plain sum, in order, of the products."""
    from swarm.planning.planners.potential import _weighted_sum

    rng = np.random.default_rng(3)
    for n in (1, 2, 5, 17, 40):
        weights, vectors = rng.normal(size=n), rng.normal(size=(n, 2))
        in_order = [0.0, 0.0]
        for w, (x, y) in zip(weights.tolist(), vectors.tolist()):
            in_order = [in_order[0] + w * x, in_order[1] + w * y]
        assert _weighted_sum(weights, vectors).tolist() == in_order


def test_orca_avoids_peers_in_a_crossing():
    result = run_episode(with_planner("orca", "crossing.toml"), seed=0)
    assert result.caught and result.collisions_robot == 0


def test_with_planner_keeps_own_parameters():
    scenario = load_scenario(SCENARIOS / "paper.toml")
    assert scenario.with_planner("soma").robots[0].planner_params == scenario.robots[0].planner_params
    assert scenario.with_planner("orca").robots[0].planner == "orca"
