"""Robot agent processes (``swarm agent``): one OS process per robot. See :mod:`swarm.agents.robot`."""
