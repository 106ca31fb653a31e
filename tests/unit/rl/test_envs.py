"""The learning environments: Gymnasium's and PettingZoo's own checkers, seeding, spaces, rewards and ends."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
pettingzoo_test = pytest.importorskip("pettingzoo.test")

import swarm  # noqa: E402
import swarm.rl  # noqa: E402  (registers swarm/Navigate-v0)
from swarm.pettingzoo import parallel_env  # noqa: E402
from swarm.rl.env import NavigateEnv  # noqa: E402
from swarm.rl.sim import CATCH_BONUS, COLLISION_PENALTY  # noqa: E402
from tests.support.procs import SCENARIOS  # noqa: E402

KINDS = [
    ("paper.toml", "r0"),  # disc sensor, holonomic, moving obstacles
    ("paper-lidar.toml", "r0"),  # a lidar: the scan in the observation
    ("mixed.toml", "diff-east"),  # a unicycle: (v, omega) actions
    ("mixed.toml", "car-west"),  # a car
    ("corridor.toml", None),  # walls: segments in the observation
]


@pytest.mark.parametrize(("scenario", "robot"), KINDS, ids=[f"{s}:{r}" for s, r in KINDS])
def test_the_gymnasium_env_passes_gymnasiums_checker(scenario, robot):
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make("swarm/Navigate-v0", scenario=SCENARIOS / scenario, robot=robot, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=3)
    image = env.render()
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3 and image.max() > image.min()


def test_the_lidar_robots_observation_holds_its_scan():
    env = NavigateEnv(SCENARIOS / "paper-lidar.toml")
    observation, _ = env.reset(seed=0)
    assert observation["scan"].shape == (360,) and observation["obstacles_mask"].sum() == 0
    assert env.observation_space.contains(observation)


@pytest.mark.parametrize(
    "scenario, robots",
    [("circle-swap-8.toml", None), ("paper-lidar.toml", None), ("mixed.toml", ["diff-east", "car-west"])],
)
def test_the_parallel_env_passes_pettingzoos_api_and_seed_tests(scenario, robots):
    env = parallel_env(scenario=SCENARIOS / scenario, robots=robots)
    pettingzoo_test.parallel_api_test(env, num_cycles=100)
    pettingzoo_test.parallel_seed_test(lambda: parallel_env(scenario=SCENARIOS / scenario, robots=robots))


def test_reset_with_a_seed_is_the_run_of_that_seed():
    """The scripted robots are the scenario's planners seeded as swarm.run seeds them: with the learner following
    the same path, a robot of the environment moves as in swarm.run."""
    scenario = swarm.load(SCENARIOS / "paper.toml", robots=2)
    reference = swarm.run(scenario, seed=7, max_ticks=40)
    env = NavigateEnv(scenario, robot="r0")
    env.reset(seed=7)
    path = reference.trajectories["r0"]
    for tick in range(40):
        if env.sim.world.done:
            break
        env.step((path[tick + 1] - env.sim.world.robot_positions[0]) / scenario.robot("r0").moving_step)
    np.testing.assert_allclose(env.sim.world.robot_positions[1], reference.trajectories["r1"][40], atol=1e-6)


def test_the_reward_is_progress_minus_contacts_plus_the_catch():
    three = SCENARIOS.parent / "tests" / "scenarios" / "three.toml"  # still targets: progress is the robot's own
    env = NavigateEnv(three, robot="a")
    step = env.scenario.robot("a").moving_step
    observation, _ = env.reset(seed=0)
    _, reward, terminated, truncated, info = env.step(observation["target"] / np.hypot(*observation["target"]))
    assert reward == pytest.approx(step, abs=1e-5) and not (terminated or truncated) and info["tick"] == 1
    rewards = []
    while not (terminated or truncated):  # straight at the target, blind to the obstacle
        observation, reward, terminated, truncated, info = env.step(observation["target"] / step)
        rewards.append(reward)
    assert terminated and info["status"] == "caught" and rewards[-1] > CATCH_BONUS - 1
    assert any(r < -COLLISION_PENALTY / 2 for r in rewards) == (info["collisions"] > 0)


def test_truncated_at_max_ticks_and_a_replaced_reward():
    env = NavigateEnv(swarm.load(SCENARIOS / "paper.toml", max_ticks=5), reward=lambda tick: 1.0)
    env.reset(seed=0)
    ends = [env.step(np.zeros(2))[1:4] for _ in range(5)]
    assert [reward for reward, _, _ in ends] == [1.0] * 5
    assert [truncated for _, _, truncated in ends] == [False] * 4 + [True] and not any(t for _, t, _ in ends)


def test_bad_arguments_are_one_line_errors():
    with pytest.raises(ValueError, match="learners \\['zz'\\] must be robots of it"):
        NavigateEnv(SCENARIOS / "paper.toml", robot="zz")
    with pytest.raises(ValueError, match="render_mode 'human'"):
        NavigateEnv(SCENARIOS / "paper.toml", render_mode="human")
    with pytest.raises(swarm.ScenarioError, match="no such file"):
        parallel_env(scenario="no/such.toml")
