"""``python -m swarm.cli ARGS``: as the ``swarm`` console script, through the same ``main``."""

import sys

from swarm.cli.app import main

if __name__ == "__main__":  # not when a spawned worker (swarm bench --jobs) imports its parent's main module
    sys.exit(main())
