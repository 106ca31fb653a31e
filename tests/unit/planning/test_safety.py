"""The half-gap rule (swarm/planning/safety.py): robots that obey it never touch along the world's straight moves.

The randomised tests draw their cases from seeded numpy streams, one seed per case (property tests without a
dependency: a failing case is named by its seed)."""

import dataclasses

import numpy as np
import pytest

from swarm.contracts import Observation, RobotBody, Sensed
from swarm.core.seeding import robot_rng
from swarm.geometry.sweep import swept_pair_gaps
from swarm.planning.planners import make_planner
from swarm.planning.planners.soma import SomaParams
from swarm.planning.safety import EPSILON, half_gap_limits, half_gap_waypoint, world_move

BOUNDS = (-10.0, -10.0, 10.0, 10.0)


def test_a_feasible_waypoint_is_returned_as_it_is():
    waypoint = np.array([0.3, 0.0])
    out, changed = half_gap_waypoint(np.zeros(2), waypoint, 0.5, 0.3, np.array([[0.0, 3.0]]), np.array([0.5]))
    assert out is waypoint and not changed
    out, changed = half_gap_waypoint(np.zeros(2), waypoint, 0.5, 0.3, np.zeros((0, 2)), np.zeros(0))
    assert out is waypoint and not changed


def test_head_on_the_move_stops_short_of_the_middle_of_the_gap():
    # gap 0.4 between the surfaces: each may cover 0.2 - EPSILON toward the other
    out, changed = half_gap_waypoint(np.zeros(2), np.array([0.3, 0.0]), 0.5, 0.3, np.array([[1.4, 0.0]]), [0.5])
    assert changed
    assert out == pytest.approx([0.2 - EPSILON, 0.0], abs=1e-12)


def test_the_projection_keeps_the_sideways_part_of_the_move():
    # peer straight ahead, waypoint ahead and to the left: the nearest feasible point slides along the limit line
    out, _ = half_gap_waypoint(np.zeros(2), np.array([0.2, 0.2]), 0.5, 0.3, np.array([[1.2, 0.0]]), [0.5])
    assert out == pytest.approx([0.1 - EPSILON, 0.2], abs=1e-12)
    short, _ = half_gap_waypoint(
        np.zeros(2), np.array([0.2, 0.2]), 0.5, 0.3, np.array([[1.2, 0.0]]), [0.5], fit="shorten"
    )
    assert short == pytest.approx([0.1 - EPSILON, 0.1 - EPSILON], abs=1e-12)


def test_robots_already_overlapping_may_not_close_in():
    normals, limits = half_gap_limits(np.zeros(2), 0.5, np.array([[0.8, 0.0]]), np.array([0.5]))
    assert limits.tolist() == [0.0] and normals.tolist() == [[1.0, 0.0]]
    out, _ = half_gap_waypoint(np.zeros(2), np.array([0.3, 0.1]), 0.5, 0.3, np.array([[0.8, 0.0]]), [0.5])
    assert out[0] <= 0.0
    on_top, _ = half_gap_waypoint(np.zeros(2), np.array([0.3, 0.1]), 0.5, 0.3, np.zeros((1, 2)), [0.5])
    assert on_top.tolist() == [0.0, 0.0]


def test_world_move_clips_to_the_step_then_to_the_bounds():
    move = world_move(np.array([9.0, 0.0]), np.array([12.0, 0.0]), 0.3, BOUNDS, 0.5)
    assert move.tolist() == pytest.approx([0.3, 0.0])
    move = world_move(np.array([9.4, 0.0]), np.array([12.0, 0.0]), 0.3, BOUNDS, 0.5)
    assert move.tolist() == pytest.approx([0.1, 0.0])


def _brute_force_nearest(here, goal, radius, step, peers, radii, bounds):
    """The feasible point nearest ``goal`` on a fine polar grid of the step's disc."""
    normals, limits = half_gap_limits(here, radius, peers, radii)
    r, a = np.meshgrid(np.linspace(0.0, step, 301), np.linspace(0.0, 2 * np.pi, 721))
    points = np.column_stack([(r * np.cos(a)).ravel(), (r * np.sin(a)).ravel()])
    ok = ((points @ normals.T) <= limits).all(axis=1)
    xmin, ymin, xmax, ymax = bounds
    ends = here + points
    ok &= (ends[:, 0] >= xmin + radius) & (ends[:, 0] <= xmax - radius)
    ok &= (ends[:, 1] >= ymin + radius) & (ends[:, 1] <= ymax - radius)
    return float(np.hypot(*(points[ok] - goal).T).min())


@pytest.mark.parametrize("seed", range(40))
def test_the_projection_is_the_nearest_feasible_point(seed):
    rng = np.random.default_rng(seed)
    here = rng.uniform(-9.3, 9.3, 2)
    step, radius = 0.3, 0.5
    peers = here + rng.uniform(-2.0, 2.0, (rng.integers(1, 6), 2))
    radii = rng.uniform(0.2, 0.6, len(peers))
    waypoint = here + rng.uniform(-0.3, 0.3, 2)
    out, _ = half_gap_waypoint(here, waypoint, radius, step, peers, radii, BOUNDS)
    goal = world_move(here, waypoint, step, BOUNDS, radius)
    move = world_move(here, out, step, BOUNDS, radius)  # a feasible waypoint is kept as it is, beyond the step too
    normals, limits = half_gap_limits(here, radius, peers, radii)
    assert ((normals @ move) <= limits + 1e-9).all()
    assert np.hypot(*move) <= step * (1 + 1e-9)
    found = float(np.hypot(*(move - goal)))
    assert found <= _brute_force_nearest(here, goal, radius, step, peers, radii, BOUNDS) + 1e-9


def _random_robots(rng):
    """2-6 robots: centre, radius, moving step and a waypoint offset that may lie beyond the step, all drawn wide so
    that pairs start apart, touching or overlapping."""
    n = int(rng.integers(2, 7))
    scale = rng.choice([0.5, 1.5, 4.0])  # crowded, close, spread
    return (
        rng.uniform(-scale, scale, (n, 2)),
        rng.uniform(0.05, 1.0, n),
        rng.uniform(0.01, 1.0, n),
        rng.uniform(-3.0, 3.0, (n, 2)) * rng.choice([0.1, 1.0], (n, 1)),
    )


@pytest.mark.parametrize("fit", ["project", "shorten"])
@pytest.mark.parametrize("bounded", [False, True])
def test_robots_that_obey_it_never_touch_along_straight_synchronous_moves(fit, bounded):
    bounds = (-2.0, -2.0, 2.0, 2.0) if bounded else None
    apart = 0
    for seed in range(1500):
        here, radii, steps, offsets = _random_robots(np.random.default_rng(seed))
        if bounds is not None:  # the world keeps every centre inside the bounds less its radius
            low, high = np.array(bounds[:2]) + radii[:, None], np.array(bounds[2:]) - radii[:, None]
            here = np.clip(here, low, np.maximum(low, high))
        ends = here.copy()
        for i in range(len(here)):
            others = np.arange(len(here)) != i
            waypoint, _ = half_gap_waypoint(
                here[i], here[i] + offsets[i], radii[i], steps[i], here[others], radii[others], bounds, fit=fit
            )
            ends[i] = here[i] + world_move(here[i], waypoint, steps[i], bounds, radii[i])  # what the world does
        for i in range(len(here)):
            for j in range(i + 1, len(here)):
                start = float(np.hypot(*(here[i] - here[j]))) - radii[i] - radii[j]
                swept = float(swept_pair_gaps(here[i], ends[i], radii[i], here[j], ends[j], radii[j]))
                if start >= 0.0:  # apart at the start: apart at every instant of the tick
                    apart += 1
                    assert swept > 0.0, (seed, i, j, start, swept)
                else:  # overlapping: never deeper
                    assert swept >= start - 1e-12, (seed, i, j, start, swept)
    assert apart > 1000  # the cases are not all overlaps


@pytest.mark.parametrize("fit", ["project", "shorten"])
def test_a_buffer_keeps_pairs_twice_as_far_apart(fit):
    """With epsilon = 0.05 a pair at least 0.1 m apart stays so along the tick, and a closer pair does not close in
    (SOMA keeps 10⁻⁶ m: half its margin stalled `pursuit`, docs/results.md)."""
    buffer = 0.05
    for seed in range(600):
        here, radii, steps, offsets = _random_robots(np.random.default_rng(seed))
        ends = here.copy()
        for i in range(len(here)):
            others = np.arange(len(here)) != i
            waypoint, _ = half_gap_waypoint(
                here[i], here[i] + offsets[i], radii[i], steps[i], here[others], radii[others], fit=fit, epsilon=buffer
            )
            ends[i] = here[i] + world_move(here[i], waypoint, steps[i], None, radii[i])
        for i in range(len(here)):
            for j in range(i + 1, len(here)):
                start = float(np.hypot(*(here[i] - here[j]))) - radii[i] - radii[j]
                swept = float(swept_pair_gaps(here[i], ends[i], radii[i], here[j], ends[j], radii[j]))
                assert swept >= min(start, 2 * buffer) - 1e-9, (seed, i, j, start, swept)


def test_without_the_rule_the_same_cases_do_touch():
    """The property above is not vacuous: the raw waypoints of the same cases touch in many of them."""
    touched = 0
    for seed in range(300):
        here, radii, steps, offsets = _random_robots(np.random.default_rng(seed))
        ends = np.array([here[i] + world_move(here[i], here[i] + offsets[i], steps[i], None, radii[i]) for i in
                         range(len(here))])  # fmt: skip
        for i in range(len(here)):
            for j in range(i + 1, len(here)):
                start = float(np.hypot(*(here[i] - here[j]))) - radii[i] - radii[j]
                swept = float(swept_pair_gaps(here[i], ends[i], radii[i], here[j], ends[j], radii[j]))
                touched += start >= 0.0 and swept < 0.0
    assert touched > 20


def _soma(robot_id, half_gap=True):
    body = RobotBody(robot_id, radius=0.5, moving_step=0.3, dt=1.0, bounds=(-50, -50, 50, 50))
    params = dataclasses.replace(SomaParams(), half_gap=half_gap)
    return make_planner(body, "soma", params, robot_rng(0, robot_id))


def _facing(tick, robot_id, here, target, peer_id, peer):
    peers = Sensed(("robot:" + peer_id,), np.array([peer], float), np.array([0.5]))
    return Observation(tick, float(tick), robot_id, np.array(here, float), np.array(target, float), peers=peers)


def test_soma_keeps_to_its_half_of_the_gap():
    # a peer 0.2 m ahead (surface to surface), right on the line to the target: the waypoint keeps to our 0.1 m
    planner = _soma("a")
    for tick in range(3):
        move = planner.plan(_facing(tick, "a", (0.0, 0.0), (10.0, 0.0), "b", (1.2, 0.0))).waypoint
        assert move[0] <= 0.1 - EPSILON + 1e-12


def test_among_four_close_peers_only_half_gap_keeps_the_waypoint_in_our_cell():
    # four peers 0.1-0.3 m away on every side: every waypoint is within a peer's reach, and the soft guards' least
    # bad one crosses the middle of a gap; the rule moves it back into our cell
    peers = np.array([[-0.389, 1.237], [0.429, -1.004], [0.872, 0.568], [-0.909, -0.662]])
    seen = Observation(
        0, 0.0, "a", np.zeros(2), np.array([10.0, 0.0]), peers=Sensed(("robot:b", "robot:c", "robot:d", "robot:e"),
        peers, np.full(4, 0.5)),
    )  # fmt: skip
    normals, limits = half_gap_limits(np.zeros(2), 0.5, peers, np.full(4, 0.5))
    assert ((normals @ _soma("a", half_gap=False).plan(seen).waypoint) > limits + 0.01).any()
    assert ((normals @ _soma("a").plan(seen).waypoint) <= limits).all()


def test_half_gap_off_gives_the_trajectories_of_before_the_rule():
    """circle-swap-8 with ``half_gap = false``: bit for bit the golden trajectory recorded before the rule existed
    (commit 1a3ab4e; with the rule on it changes, tests/golden/)."""
    from swarm.core.episode import run_episode
    from swarm.core.scenario import load_scenario
    from tests.support.golden_trajectories import ROOT, digest

    scenario = load_scenario(ROOT / "scenarios" / "circle-swap-8.toml")
    robots = tuple(
        dataclasses.replace(r, planner_params=dataclasses.replace(r.planner_params, half_gap=False))
        for r in scenario.robots
    )
    result = run_episode(dataclasses.replace(scenario, robots=robots), keep_trajectories=True)
    assert result.ticks == 63
    assert digest(result.trajectories) == "6aad791367ac5935fd3dc25733a85a1feb79c90e39d5999a9b4baf6985ab20e6"
