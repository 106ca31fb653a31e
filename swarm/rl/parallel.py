"""A PettingZoo parallel environment: every robot of a scenario an agent (or a named subset, the others by their
scenario planners), each with the spaces of :mod:`swarm.rl.spaces` and the reward of :mod:`swarm.rl.sim`::

    from swarm.pettingzoo import parallel_env
    env = parallel_env(scenario="scenarios/circle-swap-8.toml")
    observations, infos = env.reset(seed=0)
    while env.agents:
        actions = {agent: env.action_space(agent).sample() for agent in env.agents}
        observations, rewards, terminations, truncations, infos = env.step(actions)

An agent leaves ``env.agents`` once terminated (its target caught, or the run's end rule met) or truncated (the
scenario's ``max_ticks``); a robot whose agent sent no action for a tick holds.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from pettingzoo import ParallelEnv

from swarm.core.scenario import Scenario
from swarm.rl.env import _scenario
from swarm.rl.render import top_view
from swarm.rl.sim import Reward, Sim
from swarm.rl.spaces import DEFAULT_LAYOUT, Layout, action_commands, action_space, encode_views, observation_space

__all__ = ["SwarmParallelEnv", "parallel_env"]


class SwarmParallelEnv(ParallelEnv):
    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "name": "swarm_v0", "is_parallelizable": True}

    def __init__(
        self,
        scenario: str | Path | Scenario = "scenarios/circle-swap-8.toml",
        robots: Sequence[str] | None = None,
        *,
        reward: Reward | None = None,
        layout: Layout = DEFAULT_LAYOUT,
        render_mode: str | None = None,
    ):
        self.scenario = _scenario(scenario)
        self.possible_agents = list(robots) if robots is not None else [r.id for r in self.scenario.robots]
        self.sim = Sim(self.scenario, self.possible_agents, reward)
        self.layout = layout
        self.agents: list[str] = []
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: only 'rgb_array' (or None)")
        self.render_mode = render_mode
        self._seeds = np.random.SeedSequence()

    @functools.cache  # noqa: B019 (one space object per agent, as PettingZoo expects)
    def observation_space(self, agent: str):
        return observation_space(self.scenario, self.scenario.robot(agent), self.layout)

    @functools.cache  # noqa: B019
    def action_space(self, agent: str):
        return action_space()

    def _observations(self, agents: list[str]) -> dict[str, dict[str, np.ndarray]]:
        """Every agent's observation at once, from the world's views (as each agent's Observation would encode)."""
        world = self.sim.world
        velocities = np.array([self.sim.velocity[a] for a in agents], dtype=float).reshape(-1, 2)
        encoded = encode_views(
            world.views(), [world.index_of(a) for a in agents], velocities, [self.scenario.robot(a) for a in agents],
            self.sim.scenario, self.layout,
        )  # fmt: skip
        return dict(zip(agents, encoded))

    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is None:
            seed = int(np.random.default_rng(self._seeds.spawn(1)[0]).integers(0, 2**31 - 1))
        self.sim.reset(seed)
        self.agents = list(self.possible_agents)
        return self._observations(self.agents), {a: self.sim.info(a) for a in self.agents}

    def step(self, actions: dict[str, Any]):
        world = self.sim.world
        acting = [a for a in self.agents if a in actions and world.active[world.index_of(a)]]
        robots = [self.scenario.robot(a) for a in acting]
        commands = dict(zip(acting, action_commands([actions[a] for a in acting], world, robots)))
        rewards = self.sim.step(commands)
        stepped = list(self.agents)
        observations = self._observations(stepped)
        terminations, truncations = self.sim.ends(stepped)
        infos = {a: self.sim.info(a) for a in stepped}
        self.agents = [a for a in stepped if not (terminations[a] or truncations[a])]
        return observations, {a: rewards[a] for a in stepped}, terminations, truncations, infos

    def render(self):
        if self.render_mode == "rgb_array":
            return top_view(self.sim.world, tuple(self.possible_agents))
        return None

    def close(self) -> None:
        pass


def parallel_env(**kwargs: Any) -> SwarmParallelEnv:
    """``SwarmParallelEnv(**kwargs)``: ``scenario`` (path, TOML text or Scenario), ``robots`` (default: all),
    ``reward``, ``layout``, ``render_mode``."""
    return SwarmParallelEnv(**kwargs)
