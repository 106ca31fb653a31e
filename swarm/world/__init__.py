"""The world process: ground truth over Zenoh (``swarm world``). See :mod:`swarm.world.server`."""
