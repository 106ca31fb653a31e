"""Groups of flags that several verbs share, each declared once (their values' types: swarm.process.options)."""

from __future__ import annotations

import argparse

from swarm import defaults
from swarm.cli.common import non_negative_int, positive_float, positive_int

__all__ = [
    "add_executor_flags",
    "add_load_flags",
    "add_login_flags",
    "add_scenario_flags",
    "add_timing_flags",
    "add_tls_flags",
]

RUN_PLANNER_HELP = "drive every robot with this planner (soma, orca, potential, greedy)"


def add_scenario_flags(
    parser: argparse.ArgumentParser,
    *,
    seed: str | None = "run seed (default: the scenario's)",
    planner: str | None = RUN_PLANNER_HELP,
) -> None:
    """``--seed --robots --planner --moving-step --max-ticks``: what a verb changes in its scenario
    (swarm.process.options.ScenarioOverrides). ``seed``, ``planner``: the flag's help, or None for a verb without it."""
    if seed is not None:
        parser.add_argument("--seed", type=non_negative_int, default=None, help=seed)
    parser.add_argument(
        "--robots", type=positive_int, default=None, help="scale the swarm to N robots (rule in docs/scenarios.md)"
    )
    if planner is not None:
        parser.add_argument("--planner", default=None, help=planner)
    parser.add_argument(
        "--moving-step", type=positive_float, default=None, help="override every robot's moving step (m)"
    )
    parser.add_argument("--max-ticks", type=positive_int, default=None, help="override the scenario's max ticks")


def add_login_flags(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--credentials", metavar="PATH", default=None, help=what)
    parser.add_argument(
        "--insecure", action="store_true", help="no credentials: anyone who reaches the run may join, drive or forge"
    )


def add_tls_flags(parser: argparse.ArgumentParser, *, listens: bool) -> None:
    """``--tls`` (and, for a process that listens, ``--tls-names``): TLS with the run's certificates
    (swarm.process.tls)."""
    what = (
        "listen and connect over TLS with a certificate of the run's CA (made in the credentials directory's tls/ if "
        "missing)"
        if listens
        else "connect over TLS, checking the server against the run's CA (tls/ca.pem beside the credentials)"
    )
    parser.add_argument("--tls", action="store_true", help=f"{what}; tcp/ endpoints become tls/")
    if listens:
        parser.add_argument(
            "--tls-names",
            metavar="NAMES",
            default=None,
            help="with --tls: the host names and addresses clients connect to, e.g. 10.0.0.5,world.lab "
            "(default: the --listen host, or loopback)",
        )


def add_world_grace_flag(parser: argparse.ArgumentParser) -> None:
    """How long an agent or a recorder waits for a world out of sight (a cut link) before giving up."""
    parser.add_argument(
        "--world-grace",
        type=positive_float,
        default=defaults.WORLD_GRACE,
        metavar="SECONDS",
        help="seconds a world out of sight (its link cut, or it died) may take to come back, then joined again "
        f"(default {defaults.WORLD_GRACE:g})",
    )


def add_timing_flags(parser: argparse.ArgumentParser) -> None:
    """``--mode --tick-period --step-timeout --join-timeout --rejoin-timeout`` (swarm.process.options.Timing)."""
    parser.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: each tick waits for every live robot (default); realtime: fixed period",
    )
    parser.add_argument(
        "--tick-period",
        type=positive_float,
        default=defaults.TICK_PERIOD,
        help=f"realtime: seconds per tick (default {defaults.TICK_PERIOD:g})",
    )
    parser.add_argument(
        "--step-timeout",
        type=positive_float,
        default=defaults.STEP_TIMEOUT,
        help=f"lockstep: seconds to wait for the commands of a tick (default {defaults.STEP_TIMEOUT:g})",
    )
    parser.add_argument(
        "--join-timeout",
        type=positive_float,
        default=defaults.JOIN_TIMEOUT,
        help=f"seconds to wait for agents to join (default {defaults.JOIN_TIMEOUT:g})",
    )
    parser.add_argument(
        "--rejoin-timeout",
        type=positive_float,
        default=None,
        help="seconds a run whose every remaining robot is lost waits for an agent to rejoin "
        "(default: the join timeout)",
    )


def add_load_flags(parser: argparse.ArgumentParser, *, robots: int) -> None:
    """The load of a lockstep benchmark over Zenoh (perf tick, perf world): how many robots, ticks, which scenario."""
    parser.add_argument("--robots", type=positive_int, default=robots)
    parser.add_argument("--ticks", type=positive_int, default=100)
    parser.add_argument("--step-timeout", type=positive_float, default=10.0)
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        help="run this scenario (scaled to --robots, at most --ticks) instead of the circle swap",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")


def add_executor_flags(parser: argparse.ArgumentParser) -> None:
    """``--executor --jobs --address --scheduler``: where a sweep's runs are computed (swarm.analysis.executors)."""
    parser.add_argument(
        "--executor",
        choices=("local", "ray", "dask"),
        default="local",
        help="local: a pool of processes on this machine (default); ray, dask: a cluster (the cluster extra)",
    )
    parser.add_argument(
        "--jobs",
        type=positive_int,
        default=1,
        help="worker processes of the local pool, or of the local Ray or Dask cluster started without an address "
        "(default 1)",
    )
    parser.add_argument(
        "--address", default=None, help="ray: join this cluster (auto, HOST:PORT or ray://HOST:10001) instead of "
        "starting a local one"
    )  # fmt: skip
    parser.add_argument(
        "--scheduler", default=None, help="dask: this scheduler (tcp://HOST:8786) instead of a local cluster"
    )
