"""Circle swaps of any size: the file ``swarm scenario circle-swap`` writes, and ``--robots N`` on a scenario with
``scale = "circle"`` re-laying the swap on a wider circle (never copies on a grid at the centre)."""

import math

import numpy as np
import pytest

import swarm
from swarm.core.circle_swap import SPACING, circle_swap_toml, ring_radius, scale_circle
from swarm.core.scenario import ScenarioError, parse_scenario
from tests.support.procs import SCENARIOS


def _starts_and_targets(scenario):
    starts = np.array([r.start for r in scenario.robots])
    targets = {t.id: np.asarray(t.motion.position(0.0)) for t in scenario.targets}
    return starts, np.array([targets[r.target] for r in scenario.robots])


def _check_swap(scenario, count, ring, centre=(0.0, 0.0)):
    starts, targets = _starts_and_targets(scenario)
    assert [r.id for r in scenario.robots] == [f"r{k}" for k in range(count)]
    assert np.allclose(np.hypot(*(starts - centre).T), ring) and np.allclose(starts + targets, 2 * np.asarray(centre))
    gaps = np.hypot(*(starts - np.roll(starts, 1, axis=0)).T)  # neighbours: evenly spaced
    assert np.allclose(gaps, gaps[0])
    radius = scenario.robots[0].radius
    if ring > ring_radius(2, radius, at_least=0.0) + 1e-9 and count > 8:  # the spacing rule binds
        assert gaps[0] >= SPACING * 2 * radius * math.sin(math.pi / count) / (math.pi / count) - 1e-9
    xmin, ymin, xmax, ymax = scenario.bounds
    everything = np.vstack([starts, targets])
    assert (everything - radius >= [xmin, ymin]).all() and (everything + radius <= [xmax, ymax]).all()


@pytest.mark.parametrize("count", [2, 8, 40, 100, 1000])
def test_the_written_file_is_an_even_antipodal_circle_that_loads(count):
    text = circle_swap_toml(count)
    scenario = parse_scenario(text)
    assert scenario.scale == "circle" and scenario.name == f"circle-swap-{count}"
    ring = ring_radius(count, 0.5)
    assert ring == max(8.0, count * SPACING * 1.0 / (2 * math.pi))
    _check_swap(scenario, count, ring)
    assert scenario.max_ticks >= 3 * 2 * ring / 0.3


def test_the_written_files_options_and_its_refusals():
    scenario = parse_scenario(circle_swap_toml(5, radius=0.3, moving_step=0.2, sensor_range=4.0, planner="orca"))
    robot = scenario.robots[0]
    assert (robot.radius, robot.moving_step, robot.sensor_range, robot.planner) == (0.3, 0.2, 4.0, "orca")
    with pytest.raises(ScenarioError, match="at least 2 robots"):
        circle_swap_toml(1)
    with pytest.raises(ScenarioError, match="radius must be a number > 0"):
        circle_swap_toml(4, radius=0.0)


def test_robots_on_a_circle_swap_widen_the_circle_as_the_written_file_would():
    declared = swarm.load(SCENARIOS / "circle-swap-16.toml")
    scaled = swarm.load(SCENARIOS / "circle-swap-16.toml", robots=50)
    ring = ring_radius(50, 0.5, at_least=12.0)
    assert ring > 12.0
    _check_swap(scaled, 50, ring)
    assert scaled.max_ticks == math.ceil(declared.max_ticks * ring / 12.0)
    assert scaled.bounds[2] - ring == pytest.approx(declared.bounds[2] - 12.0, abs=1e-3)  # the margin kept
    written = parse_scenario(circle_swap_toml(50))
    assert np.allclose(_starts_and_targets(scaled)[0], _starts_and_targets(written)[0])


def test_robots_fewer_on_a_circle_swap_keep_the_circle_and_as_many_as_declared_is_the_file():
    fewer = swarm.load(SCENARIOS / "circle-swap-16.toml", robots=5)
    _check_swap(fewer, 5, 12.0)
    assert fewer.bounds == (-16.0, -16.0, 16.0, 16.0)
    declared = swarm.load(SCENARIOS / "circle-swap-8.toml")
    assert scale_circle(declared, 8) is declared
    with pytest.raises(ScenarioError, match="at least 2 robots"):
        swarm.load(SCENARIOS / "circle-swap-8.toml", robots=1)


def test_a_scaled_swap_runs_without_a_contact():
    result = swarm.run(swarm.load(SCENARIOS / "circle-swap-8.toml", robots=12), seed=1)
    assert result.outcome == "caught" and result.collisions == {"obstacle": 0, "robot": 0}
