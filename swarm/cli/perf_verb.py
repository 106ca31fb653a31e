"""``swarm perf WHAT``: benchmarks (speed and memory), of the core in-process and of runs over Zenoh."""

from __future__ import annotations

import argparse

from swarm.cli import perf_local, perf_sweep, perf_viewer, perf_zenoh
from swarm.cli.common import Parser

__all__ = ["register"]


def register(verbs: argparse._SubParsersAction) -> None:
    perf = verbs.add_parser("perf", help="benchmarks (speed and memory)", description="Benchmarks.")
    perf_verbs = perf.add_subparsers(dest="perf_verb", metavar="WHAT", parser_class=Parser)
    perf_verbs.required = True
    perf_local.register(perf_verbs)
    perf_zenoh.register(perf_verbs)
    perf_sweep.register(perf_verbs)
    perf_viewer.register(perf_verbs)
