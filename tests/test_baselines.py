"""The baseline planners: registered, bounded by the moving step, and behaving as their textbooks say."""

import json
import subprocess

import numpy as np
import pytest

from swarm.contracts import Observation, RobotBody, Sensed
from swarm.core.episode import run_episode
from swarm.core.scenario import load_scenario
from swarm.core.seeding import robot_rng
from swarm.planning.planners import make_planner, planner_class, planner_names
from tests.conftest import ROOT, SCENARIOS, swarm_command
from tests.procs import spawn, stop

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


def test_bench_compares_planners(tmp_path):
    report = tmp_path / "cmp.json"
    result = subprocess.run(
        swarm_command()
        + [
            "bench",
            str(SCENARIOS / "crossing.toml"),
            "--planner",
            "soma,greedy",
            "--runs",
            "2",
            "--quiet",
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert (
        lines[1].split()[0] == "planner"
        and any(line.startswith("soma") for line in lines)
        and any(line.startswith("greedy") for line in lines)
    )
    data = json.loads(report.read_text())
    assert set(data["planners"]) == {"soma", "greedy"} and data["planners"]["greedy"]["collisions_robot"] > 0


def test_an_orca_agent_process_over_zenoh(tmp_path):
    report = tmp_path / "run.json"
    run = spawn(["run", str(ROOT / "tests" / "scenarios" / "three.toml"), "--planner", "orca", "--report", str(report)])
    try:
        assert run.wait(timeout=120) == 0
    finally:
        stop(run)
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught" and data["collisions"] == {"obstacle": 0, "robot": 0}
