"""``swarm perf env``: agent-steps per second of the PettingZoo parallel environment with random actions (the
speed a learner's rollouts get), for disc sensors and for 360-beam lidars."""

from __future__ import annotations

import time
from pathlib import Path
from statistics import median
from typing import Any

import numpy as np

from swarm.core.sources import load
from swarm.rl.parallel import parallel_env

__all__ = ["env_benchmark"]

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def env_benchmark(
    robots: int = 16, steps: int = 2000, repeat: int = 3, *, lidar: bool = False, seed: int = 0
) -> dict[str, Any]:
    """``robots`` robots on a circle swap (disc sensors) or in the paper's world with 360-beam lidars, each an
    agent taking uniform random actions; ``steps`` environment steps per run (resetting when every agent is
    done), ``repeat`` runs: agent-steps per second of wall time and of CPU time, median and each run."""
    source = SCENARIOS / ("paper-lidar.toml" if lidar else "circle-swap-16.toml")
    scenario = load(source, robots=robots)
    env = parallel_env(scenario=scenario)
    rng = np.random.default_rng(seed)
    rates, cpu_rates = [], []
    for run in range(repeat):
        env.reset(seed=seed + run)
        agent_steps, started, cpu_started = 0, time.perf_counter(), time.process_time()
        for _ in range(steps):
            if not env.agents:
                env.reset(seed=seed + run)
            actions = {a: rng.uniform(-1.0, 1.0, 2).astype(np.float32) for a in env.agents}
            env.step(actions)
            agent_steps += len(actions)
        rates.append(agent_steps / (time.perf_counter() - started))
        cpu_rates.append(agent_steps / max(time.process_time() - cpu_started, 1e-9))
    return {
        "scenario": scenario.name,
        "robots": robots,
        "sensor": "lidar (360 beams)" if lidar else "disc",
        "steps": steps,
        "agent_steps_per_s": median(rates),
        "agent_steps_per_s_runs": rates,
        # per second of this process's CPU time: what a core of its own gives, where the machine is shared
        "agent_steps_per_cpu_s": median(cpu_rates),
        "agent_steps_per_cpu_s_runs": cpu_rates,
    }
