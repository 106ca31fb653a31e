"""The world process: ground truth over Zenoh (``swarm world``). See :mod:`world.server`."""
