"""The ``swarm`` command line. Thin: parse, call the core, print. Bad input → one line on stderr, exit 2.

One module per verb (or group of verbs that share their work), each with ``register(verbs)`` adding its parser;
swarm.cli.app puts them together. Imports of the core happen in the verbs that need them: every agent, world and
recorder process starts through here, and a verb should not pay for the modules of the others.
"""

from swarm.cli.app import build_parser, main

__all__ = ["build_parser", "main"]
