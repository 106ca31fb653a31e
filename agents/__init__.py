"""Robot agent processes (``swarm agent``): one OS process per robot. See :mod:`agents.robot`."""
