"""Learning against swarm: a Gymnasium environment (one learner, the other robots by their planners) and a
PettingZoo parallel environment (every robot, or a named subset, an agent). Needs the ``rl`` extra
(``pip install -e '.[rl]'``: gymnasium, pettingzoo). Importing this package registers ``swarm/Navigate-v0``."""

from __future__ import annotations

try:
    import gymnasium
    import pettingzoo  # noqa: F401  (swarm.rl.parallel's)
except ImportError as exc:  # said once, with the fix, instead of a bare "No module named ..."
    raise ImportError(f"swarm.rl needs the rl extra: pip install -e '.[rl]' (gymnasium, pettingzoo): {exc}") from None

__all__ = ["ENV_ID"]

ENV_ID = "swarm/Navigate-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="swarm.rl.env:NavigateEnv")
