"""The learning environments see what an agent receives: at every tick of a seeded run, the environment's
observation of a robot holds the same values as the sense message the robot's agent gets over Zenoh."""

import json
import time

import numpy as np
import pytest

pytest.importorskip("gymnasium")

import swarm
from swarm.protocol import Sense, decode
from swarm.protocol.convert import observation_from_sense
from swarm.rl.env import NavigateEnv
from swarm.rl.spaces import encode
from tests.support.procs import SCENARIOS, endpoint, spawn, stop
from tests.support.zenoh_tap import Tap

TICKS = 60


def test_the_environments_observation_is_the_agents_sense_message(tmp_path):
    where, run_id = endpoint(), "rl-wire"
    paper = str(SCENARIOS / "paper.toml")
    common = ["--robots", "3", "--seed", "4", "--max-ticks", str(TICKS)]
    world = spawn(
        ["world", paper, "--listen", where, "--run-id", run_id, "--wait-for-recorder", "--insecure", *common],
        log=tmp_path / "world.log",
    )
    agents = [
        spawn(["agent", "--connect", where, "--run-id", run_id, "--robot", r, "--insecure"]) for r in ("r0", "r1", "r2")
    ]
    try:
        with Tap(where, run_id) as tap:
            token = tap.declare_token("recorder/alive")  # the world starts once a recorder is there: nothing missed
            assert world.wait(timeout=120) == 0, (tmp_path / "world.log").read_text()[-2000:]
            time.sleep(0.3)
            token.undeclare()
            raw = list(tap.messages)
    finally:
        stop(world, *agents)
    senses = {m.tick: m for m in (decode(p, Sense) for k, p in raw if k.endswith("/sense/r0"))}
    states = {s["tick"]: s for s in (json.loads(p) for k, p in raw if k.endswith("/state"))}
    assert len(senses) >= TICKS // 2

    scenario = swarm.load(paper, robots=3, seed=4, max_ticks=TICKS)
    env = NavigateEnv(scenario, robot="r0")
    observation, _ = env.reset(seed=4)
    robot = scenario.robot("r0")
    compared = 0
    for tick in range(TICKS):
        if tick in senses:
            wire = encode(
                observation_from_sense(senses[tick]), env.sim.velocity["r0"], robot, env.sim.scenario, env.layout
            )
            assert wire.keys() == observation.keys()
            for field, values in wire.items():
                np.testing.assert_allclose(observation[field], values, atol=1e-6, err_msg=f"tick {tick}: {field}")
            compared += 1
        if tick + 1 not in states:
            break
        reached = next(r["position"] for r in states[tick + 1]["robots"] if r["id"] == "r0")
        action = (np.asarray(reached) - env.sim.world.robot_positions[0]) / robot.moving_step
        observation, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    assert compared >= TICKS // 2
