"""The PettingZoo environment encodes every agent's observation at once from the world's views (encode_views); it
must give, bit for bit, what encoding each robot's own Observation gives (the one its agent gets over Zenoh) —
discs, peers, shapes, map segments and scans, for every robot and for a subset in any order."""

import numpy as np
import pytest

pytest.importorskip("gymnasium")

import swarm
from swarm.core.episode import build_planners, command_of
from swarm.core.simulation import World
from swarm.rl.spaces import DEFAULT_LAYOUT, Layout, action_command, action_commands, encode, encode_views
from tests.support.procs import SCENARIOS

CASES = [
    ("circle-swap-8.toml", DEFAULT_LAYOUT),  # peers
    ("paper.toml", Layout(bodies=2, segments=1)),  # moving discs, more sensed than rows
    ("rooms.toml", Layout(bodies=3, segments=5)),  # shapes
    ("maze.toml", DEFAULT_LAYOUT),  # a map's segments
    ("paper-lidar.toml", DEFAULT_LAYOUT),  # a scan
    ("mixed.toml", DEFAULT_LAYOUT),  # unicycles and cars beside holonomic robots
]


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(
        a[k].dtype == b[k].dtype and a[k].shape == b[k].shape and a[k].tobytes() == b[k].tobytes() for k in a
    )


@pytest.mark.parametrize(("name", "layout"), CASES, ids=[c[0] for c in CASES])
def test_encoding_the_views_at_once_is_encoding_each_observation(name, layout):
    scenario = swarm.load(SCENARIOS / name, seed=4)
    world, planners = World(scenario), build_planners(scenario, 4)
    ids = list(world.robot_ids)
    subset = ids[::-2]  # some robots, in another order
    rng = np.random.default_rng(0)
    compared = 0
    for _ in range(30):
        velocities = rng.normal(size=(len(ids), 2))
        for chosen in (ids, subset):
            where = [ids.index(r) for r in chosen]
            batch = encode_views(
                world.views(), [world.index_of(r) for r in chosen], velocities[where],
                [scenario.robot(r) for r in chosen], scenario, layout,
            )  # fmt: skip
            for k, robot in enumerate(chosen):
                one = encode(world.observe(robot), velocities[where[k]], scenario.robot(robot), scenario, layout)
                assert _same(batch[k], one), (name, world.tick, robot)
                compared += 1
        world.step({r: command_of(p.plan(world.observe(r))) for r, p in planners.items() if world.active[ids.index(r)]})
        if world.done:
            break
    assert compared >= 20


def test_actions_at_once_are_each_action_alone_and_a_wrong_shape_is_one_line():
    scenario = swarm.load(SCENARIOS / "mixed.toml")
    world = World(scenario)
    robots = [scenario.robot(r) for r in world.robot_ids]
    actions = np.random.default_rng(1).uniform(-1.5, 1.5, (len(robots), 2)).astype(np.float32)
    together = action_commands(list(actions), world, robots)
    for action, robot, command in zip(actions, robots, together):
        alone = action_command(action, world, robot)
        if robot.kinematics.kind == "holonomic":  # a waypoint
            assert np.asarray(alone).tobytes() == np.asarray(command).tobytes()
        else:
            assert alone == command
    with pytest.raises(ValueError, match=r"an action is 2 numbers .* not of shape \[\(3,\)\]"):
        action_commands([np.zeros(3)], world, robots[:1])
