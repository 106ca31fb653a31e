"""``swarm.pettingzoo.parallel_env(scenario=...)``: the PettingZoo parallel environment of :mod:`swarm.rl.parallel`
(needs the ``rl`` extra)."""

from swarm.rl.parallel import SwarmParallelEnv, parallel_env

__all__ = ["SwarmParallelEnv", "parallel_env"]
