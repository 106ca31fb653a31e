"""The parser of every verb, and ``main``: parse, call the verb, turn its errors into one line and an exit code."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from swarm.cli import (
    agent_verb,
    agents_verb,
    bench_verb,
    floor_verb,
    perf_verb,
    plot_verb,
    record_verb,
    render_verb,
    ros2_verb,
    router_verb,
    run_verb,
    scenario_verb,
    sweep_verb,
    teleop_verb,
    validate_verb,
    world_verb,
)
from swarm.cli.common import Parser, UsageError
from swarm.defaults import Exit

__all__ = ["build_parser", "main"]

HIDDEN = frozenset({"template"})  # invoked by swarm run, not by people: not listed in swarm --help


class _Verbs(dict):
    """The verbs as argparse lists them (``invalid choice ... choose from``): each may be invoked, the hidden ones
    are not listed."""

    def __iter__(self):
        return (name for name in dict.__iter__(self) if name not in HIDDEN)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="swarm", description="Swarm robots that flow like water: SOMA on an imaginary map.")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=Parser)
    verbs.required = True
    for module in (
        bench_verb,
        sweep_verb,
        plot_verb,
        validate_verb,
        scenario_verb,
        run_verb,
        record_verb,
        render_verb,
        world_verb,
        router_verb,
        ros2_verb,
        teleop_verb,
        agent_verb,
        agents_verb,
    ):
        module.register(verbs)
    _register_template(verbs)
    floor_verb.register(verbs)
    perf_verb.register(verbs)
    # help=SUPPRESS alone still lists a verb (as "==SUPPRESS==") before Python 3.14
    verbs._choices_actions = [a for a in verbs._choices_actions if a.dest not in HIDDEN]
    verbs.choices = _Verbs(verbs.choices)
    return parser


def _register_template(verbs: argparse._SubParsersAction) -> None:
    template = verbs.add_parser(
        "template",
        help=argparse.SUPPRESS,
        description="Import what agents need except Zenoh, then fork one agent (swarm agent ARGS) per JSON request "
        "read from the control socket; started by swarm run and swarm perf tick (not for direct use).",
    )
    template.add_argument("--control-fd", type=int, required=True, help="the launcher's socket (a file descriptor)")
    # at once: no Zenoh here, nothing to close; the interpreter's teardown would only keep it around
    template.set_defaults(func=template_verb, exit_at_once=True)


def template_verb(args: argparse.Namespace) -> int:
    """``swarm template``: the agent template (swarm.agents.template); each agent it forks runs :func:`main`."""
    from swarm.agents.template import prepare, serve

    prepare()  # before any fork: everything agents import, except Zenoh
    parser = build_parser()  # once, for every agent forked
    return serve(args.control_fd, lambda argv: main(argv, parser))


def _is_scenario_error(exc: Exception) -> bool:
    scenario = sys.modules.get("swarm.core.scenario")  # only a verb that imported it can raise one
    return scenario is not None and isinstance(exc, scenario.ScenarioError)


def main(argv: Sequence[str] | None = None, parser: argparse.ArgumentParser | None = None) -> int:
    """Run ``swarm ARGV``; its exit code. Without ``argv`` this is the process's own command line (the console
    script and ``python -m swarm.cli`` both end here): a verb that asks for it (``exit_at_once``: record, template)
    then ends the process at once, without the interpreter's teardown."""
    parser = parser or build_parser()
    args = parser.parse_args(argv)
    code = _call(args)
    if argv is None and getattr(args, "exit_at_once", False):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _call(args: argparse.Namespace) -> int:
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except Exception as exc:
        if not (isinstance(exc, UsageError) or _is_scenario_error(exc)):
            raise
        print(f"swarm {args.verb}: error: {exc}", file=sys.stderr)
        return Exit.USAGE
    except KeyboardInterrupt:
        print(f"swarm {args.verb}: interrupted", file=sys.stderr)
        return Exit.INTERRUPTED
