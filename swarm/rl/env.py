"""``swarm/Navigate-v0``: a Gymnasium environment where the learner drives one robot of a scenario and the others
run their scenario planners. ``import swarm.rl`` registers it (or name it ``"swarm.rl:swarm/Navigate-v0"``)::

    import gymnasium, swarm.rl
    env = gymnasium.make("swarm/Navigate-v0", scenario="scenarios/paper.toml", robot="r0")

Spaces: :mod:`swarm.rl.spaces`; reward: :func:`swarm.rl.sim.default_reward` (``reward=`` replaces it);
``terminated`` when the robot is out of the run (its target caught, or the run's end rule met), ``truncated`` at
the scenario's ``max_ticks``. ``reset(seed=s)`` starts the run of seed s: the same world noise and planners as
``swarm run --seed s``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium
import numpy as np

from swarm.core.scenario import Scenario
from swarm.core.sources import load
from swarm.rl.render import top_view
from swarm.rl.sim import Reward, Sim
from swarm.rl.spaces import DEFAULT_LAYOUT, Layout, action_command, action_space, encode, observation_space

__all__ = ["NavigateEnv"]


def _scenario(scenario: str | Path | Scenario) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    return load(scenario)


class NavigateEnv(gymnasium.Env):
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        scenario: str | Path | Scenario = "scenarios/paper.toml",
        robot: str | None = None,
        *,
        reward: Reward | None = None,
        layout: Layout = DEFAULT_LAYOUT,
        render_mode: str | None = None,
    ):
        self.scenario = _scenario(scenario)
        self.robot = robot if robot is not None else self.scenario.robots[0].id
        self.sim = Sim(self.scenario, [self.robot], reward)
        self.spec_robot = self.scenario.robot(self.robot)
        self.layout = layout
        self.observation_space = observation_space(self.scenario, self.spec_robot, layout)
        self.action_space = action_space()
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: only 'rgb_array' (or None)")
        self.render_mode = render_mode

    def _observation(self) -> dict[str, np.ndarray]:
        observation = self.sim.observe(self.robot)
        return encode(observation, self.sim.velocity[self.robot], self.spec_robot, self.sim.scenario, self.layout)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        run_seed = seed if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        self.sim.reset(run_seed)
        return self._observation(), self.sim.info(self.robot)

    def step(self, action):
        world = self.sim.world
        commands = {}
        if world.active[world.index_of(self.robot)]:
            commands[self.robot] = action_command(action, world, self.spec_robot)
        reward = self.sim.step(commands)[self.robot]
        terminated, truncated = self.sim.terminated(self.robot), self.sim.truncated(self.robot)
        return self._observation(), reward, terminated, truncated, self.sim.info(self.robot)

    def render(self):
        if self.render_mode == "rgb_array":
            return top_view(self.sim.world, (self.robot,))
        return None
