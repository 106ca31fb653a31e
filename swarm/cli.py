"""The ``swarm`` command line. Thin: parse, call the core, print. Bad input → one line on stderr, exit 2."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from swarm import defaults
from swarm.defaults import Exit

if TYPE_CHECKING:
    from swarm.core.scenario import Scenario

# Imports of the core happen in the verbs that need them: every agent, world and recorder process starts through
# here, and a verb should not pay for the modules of the others.

__all__ = ["main"]


class UsageError(Exception):
    """A problem with what the user asked for; printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:  # one line, not usage + traceback-like noise
        self.exit(Exit.USAGE, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _int_at_least(minimum: int) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
        return value

    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _scenario(args: argparse.Namespace) -> Scenario:
    from swarm.core.scenario import load_scenario
    from swarm.core.scenario_checks import scenario_warnings

    scenario = load_scenario(args.scenario)
    if getattr(args, "planner", None) is not None and getattr(args, "verb", "") != "bench":
        scenario = scenario.with_planner(_one_planner(args.planner))
    if getattr(args, "robots", None) is not None:
        from swarm.core.scaling import scale_robots

        scenario = scale_robots(scenario, args.robots)
    scenario = scenario.with_overrides(
        seed=getattr(args, "seed", None),
        moving_step=getattr(args, "moving_step", None),
        max_ticks=getattr(args, "max_ticks", None),
    )
    if getattr(args, "verb", "") in ("bench", "run", "floor"):  # the world and agents of a run are quiet
        for warning in scenario_warnings(scenario):
            print(f"warning: {warning}", file=sys.stderr)
    return scenario


def _check_writable(path: str | None, what: str) -> None:
    """Fail before any work if ``path`` cannot be written (its folder is created, as for reports)."""
    if path is None:
        return
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot write {what} {path}: {exc.strerror}") from None
    if target.is_dir():
        raise UsageError(f"cannot write {what} {path}: it is a directory")
    if not os.access(target.parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise UsageError(f"cannot write {what} {path}: permission denied")


def _write_json(path: str | None, payload: dict[str, Any]) -> None:
    if path is None:
        return
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(json.dumps(payload, indent=2) + "\n", encoding="utf-8")
    except OSError as exc:
        raise UsageError(f"cannot write report {path}: {exc.strerror}") from None


# -- verbs ---------------------------------------------------------------------------------------------------------


def cmd_bench(args: argparse.Namespace) -> int:
    from swarm.analysis.bench import format_summary, progress_printer, run_bench

    scenario = _scenario(args)
    planners = _planner_list(args.planner)
    _check_writable(args.record, "recording")
    if len(planners) > 1:
        if args.record:
            raise UsageError("--record takes one planner; run each planner on its own to record it")
        from swarm.analysis.bench import format_comparison

        summaries = {}
        for name in planners:
            if not args.quiet:
                print(f"{name}:", file=sys.stderr)
            progress = None if args.quiet else progress_printer(label=f"runs ({name})")
            summaries[name] = run_bench(
                scenario.with_planner(name), args.runs, seed=args.seed, jobs=args.jobs, progress=progress
            )
        print(f"{scenario.name}: {args.runs} seeds from {summaries[planners[0]]['base_seed']}")
        print(format_comparison(summaries))
        _write_json(args.report, {"scenario": scenario.name, "runs": args.runs, "planners": summaries})
        if args.report:
            print(f"report: {args.report}")
        return 0
    if planners:
        scenario = scenario.with_planner(planners[0])
    progress = None if args.quiet else progress_printer()
    paths: dict | None = {} if args.record else None
    summary = run_bench(scenario, args.runs, seed=args.seed, jobs=args.jobs, progress=progress, trajectories=paths)
    print(format_summary(summary))
    _write_json(args.report, summary)
    if args.report:
        print(f"report: {args.report}")
    if args.record:
        import numpy as np

        from swarm.recording.bench_recording import record_bench

        longest = max((r["steps"] for r in summary["per_run"]), default=0)
        times = np.arange(longest + 1) * scenario.dt
        bodies = {f"obstacle {o.id}": o.motion.positions(times) for o in scenario.obstacles}
        bodies.update({f"target {t.id}": t.motion.positions(times) for t in scenario.targets})
        try:
            record_bench(args.record, summary, paths, bodies)
        except (OSError, RuntimeError) as exc:  # rerun reports a file it cannot create as a RuntimeError
            raise UsageError(f"cannot write recording {args.record}: {exc}") from None
        print(f"recording: {args.record} (open it with: rerun {args.record})")
    return 0


def _one_planner(text: str) -> str:
    names = _planner_list(text)
    if len(names) != 1:
        raise UsageError("--planner takes one name here")
    return names[0]


def _planner_list(text: str | None) -> list[str]:
    from swarm.planning.planners import planner_names

    if text is None:
        return []
    names = [n.strip() for n in text.split(",") if n.strip()]
    known = planner_names()
    for name in names:
        if name not in known:
            raise UsageError(f"--planner {name}: unknown planner (known: {', '.join(known)})")
    if not names:
        raise UsageError("--planner: give one name or a comma-separated list")
    return names


def cmd_validate(args: argparse.Namespace) -> int:
    """One line per file (errors on stderr, each naming its file as its first word), every file checked."""
    from swarm.core.scenario import ScenarioError, load_scenario
    from swarm.core.scenario_checks import scenario_warnings

    failed = 0
    for path in args.scenarios:
        try:
            scenario = load_scenario(path)
        except ScenarioError as exc:
            print(exc, file=sys.stderr)
            failed += 1
            continue
        for warning in scenario_warnings(scenario):
            print(f"warning: {warning}", file=sys.stderr)
        shapes = f" and {len(scenario.shapes)} shape(s)" if scenario.shapes else ""
        extras = []
        if scenario.map is not None:
            height, width = scenario.map.occupied.shape
            extras.append(f"a {width} x {height}-cell map ({len(scenario.map.segments)} surface segments)")
        kinds = Counter(r.kinematics.kind for r in scenario.robots if r.kinematics.kind != "holonomic")
        kinds.update("lidar" for r in scenario.robots if r.sensor.is_lidar)
        extras += [f"{count} {kind}" for kind, count in sorted(kinds.items())]
        print(
            f"{path}: ok: {len(scenario.robots)} robot(s), {len(scenario.obstacles)} obstacle(s){shapes}, "
            f"{len(scenario.targets)} target(s), max {scenario.max_ticks} ticks of {scenario.dt:g} s"
            + "".join(f"; {extra}" for extra in extras)
        )
    return Exit.USAGE if failed else Exit.OK


def cmd_floor(args: argparse.Namespace) -> int:
    from swarm.analysis.floor import steps_floor

    scenario = _scenario(args)
    try:
        robots = scenario.robots if args.robot is None else (scenario.robot(args.robot),)
    except KeyError as exc:
        raise UsageError(exc.args[0]) from None
    results = []
    for robot in robots:
        result = steps_floor(scenario, robot, resolution=args.resolution)
        results.append(
            {
                "robot": robot.id,
                "moving_step": robot.moving_step,
                "floor_ticks": result.ticks,
                "resolution": args.resolution,
            }
        )
        when = f"tick {result.ticks}" if result.ticks is not None else f"not within {scenario.max_ticks} ticks"
        print(
            f"{robot.id}: earliest possible catch {when} (moving step {robot.moving_step:g} m, grid "
            f"{args.resolution:g} m, perfect knowledge)"
        )
    _write_json(args.report, {"scenario": scenario.name, "floors": results})
    return 0


def cmd_perf_tick(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import tick_benchmark

    try:
        result = tick_benchmark(
            args.robots,
            args.ticks,
            step_timeout=args.step_timeout,
            insecure=args.insecure,
            scenario_file=args.scenario,
            agent_start=args.agent_start,
            planner=None if args.planner is None else _one_planner(args.planner),
        )
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
    else:
        ms, floor, pss = result["tick_ms"] or {}, result["floor"], result["pss_mb_per_robot"] or {}
        run_plan = result["breakdown_ms"]["agent_plan"] or {}
        print(
            f"{result['robots']} robots, {result['ticks']} ticks: {result['ticks_per_s']:.1f} ticks/s, "
            f"tick p50 {ms.get('p50', float('nan')):.1f} ms p99 {ms.get('p99', float('nan')):.1f} ms; "
            f"floor {floor['floor_ms']:.1f} ms ({result['robots']} x plan p50 {floor['plan_ms']['p50']:.2f} ms / "
            f"{floor['cores']} cores), tick p50 / floor {result['tick_over_floor'] or float('nan'):.2f}; "
            f"the agents' plans in the run p50 {run_plan.get('p50', float('nan')):.2f} ms "
            f"({result['run_plan_over_alone'] or float('nan'):.2f} x alone); "
            f"launch to first tick {result['startup_s']:.2f} s; PSS per agent median "
            f"{pss.get('median', float('nan')):.1f} MB, max {pss.get('max', float('nan')):.1f} MB "
            f"({result['rss_mb_per_robot']:.0f} MB RSS peak)"
        )
    return 0


def cmd_perf_world(args: argparse.Namespace) -> int:
    from swarm.analysis.world_bench import world_benchmark
    from swarm.core.scenario import MAX_BODIES

    try:
        if args.scenario and (args.spacing is not None or args.obstacles or args.walls):
            raise UsageError("--spacing, --obstacles and --walls shape the circle swap: not with --scenario")
        if args.obstacles + args.walls > MAX_BODIES:
            raise UsageError(
                f"--obstacles and --walls: at most {MAX_BODIES} together (a scenario's limit), "
                f"got {args.obstacles + args.walls}"
            )
        result = world_benchmark(
            args.robots,
            args.ticks,
            step_timeout=args.step_timeout,
            scenario_file=args.scenario,
            spacing=args.spacing,
            obstacles=args.obstacles,
            walls=args.walls,
        )
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
    else:
        ms, cpu = result["tick_ms"] or {}, result["world_cpu_us_per_robot_tick"]
        print(
            f"{result['robots']} robots, {result['ticks']} ticks: {result['ticks_per_s']:.1f} ticks/s, "
            f"tick p50 {ms.get('p50', float('nan')):.1f} ms p99 {ms.get('p99', float('nan')):.1f} ms, "
            f"world CPU {cpu if cpu is not None else float('nan'):.1f} us per robot per tick, "
            f"{result['missed_ticks']} missed"
        )
    return 0


def cmd_perf_record(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import record_benchmark

    try:
        result = record_benchmark(args.robots, args.ticks, args.map_every, args.repeat)
    except RuntimeError as exc:
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['robots']} robots, {result['ticks']} ticks, medians of {result['repeat']} interleaved "
            f"pairs: ticking {result['ticking_s_plain']:.2f} s plain, "
            f"{result['ticking_s_recorded']:.2f} s recorded ({100 * result['ticking_overhead']:+.0f} %); "
            "launch to first tick "
            f"{result['startup_s_plain']:.2f} s / {result['startup_s_recorded']:.2f} s; launch to end "
            f"{result['wall_s_plain']:.2f} s / {result['wall_s_recorded']:.2f} s "
            f"({100 * result['wall_overhead']:+.0f} %, "
            f"median of pair ratios {100 * result['wall_overhead_paired']:+.0f} %); CPU of all processes "
            f"{result['cpu_s_plain']:.2f} / {result['cpu_s_recorded']:.2f} s ({100 * result['cpu_overhead']:+.0f} %); "
            f".rrd {result['rrd_mb']:.1f} MB"
        )
    return 0


def _endpoint(text: str) -> str:
    from swarm.process.endpoints import EndpointError, check_endpoint

    try:
        return check_endpoint(text)
    except EndpointError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _identifier(what: str) -> Callable[[str], str]:
    def parse(text: str) -> str:
        from swarm.protocol import valid_id

        if not valid_id(text):
            raise argparse.ArgumentTypeError(f"{what} {text!r} must be 1-64 letters, digits, '_', '-', '.'")
        return text

    return parse


_run_id = _identifier("run id")
_robot_id = _identifier("robot id")


def _login(args: argparse.Namespace, user: str):
    """The credentials of ``user`` for this run (``--credentials``), or None with ``--insecure``."""
    from swarm.process.credentials import CredentialsError, load_credentials

    if args.insecure and args.credentials:
        raise UsageError("--credentials and --insecure: give one")
    if args.insecure:
        return None
    if not args.credentials:
        raise UsageError(
            f"give --credentials FILE ({user}'s, from the run's credentials: see swarm world --credentials) "
            "or --insecure"
        )
    try:
        return load_credentials(args.credentials, run_id=args.run_id, user=user)
    except CredentialsError as exc:
        raise UsageError(str(exc)) from None


def _world_login(args: argparse.Namespace, scenario: Scenario):
    """The world's credentials for this run, every user's file made in the ``--credentials`` directory if missing
    (or None with ``--insecure``)."""
    from swarm.process.credentials import CredentialsError, ensure_credentials, load_credentials, run_users
    from swarm.protocol.access import WORLD

    if args.insecure and args.credentials:
        raise UsageError("--credentials and --insecure: give one")
    if args.insecure:
        return None
    if not args.credentials:
        raise UsageError("give --credentials DIR (each role's file is made there if missing) or --insecure")
    folder = Path(args.credentials)
    if folder.exists() and not folder.is_dir():
        raise UsageError(f"--credentials {folder}: the world takes the run's credentials directory")
    try:
        ensure_credentials(folder, args.run_id, run_users([r.id for r in scenario.robots]))
        return load_credentials(folder, run_id=args.run_id, user=WORLD)
    except (CredentialsError, OSError) as exc:
        raise UsageError(f"--credentials {folder}: {exc}") from None


def cmd_world(args: argparse.Namespace) -> int:
    from swarm.session.world_host import WorldSettings
    from swarm.world.server import WorldOptions, serve_world

    scenario = _scenario(args)
    _check_writable(args.report, "report")
    settings = WorldSettings(
        run_id=args.run_id,
        mode=args.mode,
        tick_period=args.tick_period,
        step_timeout=args.step_timeout,
        join_timeout=args.join_timeout,
        rejoin_timeout=args.rejoin_timeout,
        wait_for_recorder=args.wait_for_recorder,
        trajectories=args.trajectories,
    )
    credentials = _world_login(args, scenario)
    if args.router and args.connect:
        raise UsageError("--router and --connect: behind a router the world connects to it alone")
    listen, connect = (None, (args.router,)) if args.router else (args.listen, tuple(args.connect))
    options = WorldOptions(listen, settings, args.report, args.zenoh_config, connect, credentials)
    try:
        return serve_world(scenario, scenario.seed, options)
    except ConnectionError as exc:
        raise UsageError(
            f"cannot {'reach the router ' + args.router if args.router else 'listen on ' + args.listen}: {exc}"
        ) from None


def cmd_router(args: argparse.Namespace) -> int:
    from swarm.process.credentials import CredentialsError, load_credentials
    from swarm.protocol.access import WORLD
    from swarm.world.router import serve_router

    if args.zenoh_config and not Path(args.zenoh_config).is_file():
        raise UsageError(f"--zenoh-config {args.zenoh_config}: no such file")
    if args.insecure == bool(args.credentials):
        raise UsageError("give --credentials DIR (the run's, as swarm world makes them) or --insecure")
    credentials = None
    if args.credentials:
        try:
            credentials = load_credentials(args.credentials, run_id=args.run_id, user=WORLD)
        except CredentialsError as exc:
            raise UsageError(str(exc)) from None
    listen = args.listen or ["tcp/127.0.0.1:7447"]
    try:
        return serve_router(listen, args.zenoh_config, credentials)
    except ConnectionError as exc:
        raise UsageError(f"cannot listen on {', '.join(listen)}: {exc}") from None


def cmd_ros2(args: argparse.Namespace) -> int:
    from swarm.agents.ros2 import Ros2Options, run_ros2_bridge
    from swarm.protocol.access import robot_user

    if not 0.0 <= args.wait <= 1.0:
        raise UsageError(f"--wait {args.wait:g}: must be in [0, 1] (a share of the step timeout)")
    try:
        import rosbags  # noqa: F401  (the ROS 2 message definitions and CDR)
    except ImportError:
        raise UsageError("swarm ros2 needs the ros2 extra: pip install 'swarm-soma[ros2]'") from None
    credentials = _login(args, robot_user(args.robot))
    options = Ros2Options(
        connect=args.connect,
        run_id=args.run_id,
        robot=args.robot,
        credentials=credentials,
        ros_connect=args.ros_connect,
        namespace=args.namespace,
        distro=args.ros_distro,
        domain=args.domain,
        stamped_cmd_vel=args.cmd_vel == "stamped",
        wait=args.wait,
        join_timeout=args.join_timeout,
        zenoh_config=args.zenoh_config,
    )
    return run_ros2_bridge(options)


def cmd_agent(args: argparse.Namespace) -> int:
    from swarm.agents.robot import AgentOptions, run_agent_process
    from swarm.session.agent import AgentSettings

    if args.map_every is not None and not args.debug:
        raise UsageError("--map-every applies to the planning data: add --debug")
    settings = AgentSettings(
        run_id=args.run_id,
        robot=args.robot,
        debug=args.debug,
        map_every=defaults.MAP_EVERY if args.map_every is None else args.map_every,
    )
    from swarm.protocol.access import robot_user

    credentials = _login(args, robot_user(args.robot))
    return run_agent_process(
        AgentOptions(args.connect, settings, args.join_timeout, zenoh_config=args.zenoh_config, credentials=credentials)
    )


def cmd_template(args: argparse.Namespace) -> int:
    from swarm.agents.template import prepare, serve

    prepare()  # before any fork: everything agents import, except Zenoh
    parser = build_parser()  # once, for every agent forked
    code = serve(args.control_fd, lambda argv: main(argv, parser))
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)  # at once: no Zenoh here, nothing to close; the interpreter's teardown would only keep it around


def cmd_record(args: argparse.Namespace) -> int:
    from swarm.process.preload import preload

    preload("swarm.recording.run", "warm_up")  # rerun loads while the recorder connects and waits for the world
    from swarm.world.recorder import RecorderOptions, run_recorder

    _check_writable(args.out, "recording")
    return run_recorder(
        RecorderOptions(
            connect=args.connect,
            run_id=args.run_id,
            out=args.out,
            join_timeout=args.join_timeout,
            viewer=args.viewer,
            zenoh_config=args.zenoh_config,
            map_robot=args.map_robot,
            credentials=_login(args, "recorder"),
        )
    )


def cmd_run(args: argparse.Namespace) -> int:
    from swarm.process.launcher import RunOptions, launch

    scenario = _scenario(args)
    recording_flags = [
        flag
        for flag, value in (("--viewer", args.viewer), ("--map-every", args.map_every), ("--map-robot", args.map_robot))
        if value not in (None, False)
    ]
    if args.record is None and recording_flags:
        raise UsageError(f"{recording_flags[0]} applies to a recording: add --record PATH")
    _check_writable(args.record, "recording")
    _check_writable(args.report, "report")
    robots = {x.id for x in scenario.robots}
    for flag, named in [("--external", r) for r in args.external] + [("--map-robot", args.map_robot)]:
        if named is not None and named not in robots:
            raise UsageError(f"{flag} {named}: no such robot (robots: {_some(r.id for r in scenario.robots)})")
    options = RunOptions(
        scenario=args.scenario,
        planner=args.planner,
        robot_ids=tuple(r.id for r in scenario.robots),
        max_ticks=scenario.max_ticks,
        seed=args.seed,
        mode=args.mode,
        moving_step=args.moving_step,
        robots=args.robots,
        max_ticks_override=args.max_ticks,
        report=args.report,
        listen=args.listen,
        tick_period=args.tick_period,
        step_timeout=args.step_timeout,
        join_timeout=args.join_timeout,
        rejoin_timeout=args.rejoin_timeout,
        trajectories=args.trajectories,
        external=tuple(args.external),
        record=args.record,
        viewer=args.viewer,
        map_every=defaults.MAP_EVERY if args.map_every is None else args.map_every,
        run_id=args.run_id,
        map_robot=args.map_robot,
        credentials=args.credentials,
        insecure=args.insecure,
    )
    return launch(options)


def _some(names, limit: int = 8) -> str:
    names = list(names)
    return ", ".join(names[:limit]) + (f", … ({len(names)} in all)" if len(names) > limit else "")


def _add_login_flags(parser: argparse.ArgumentParser, what: str) -> None:
    parser.add_argument("--credentials", metavar="PATH", default=None, help=what)
    parser.add_argument(
        "--insecure", action="store_true", help="no credentials: anyone who reaches the run may join, drive or forge"
    )


def _add_timing_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--mode",
        choices=("lockstep", "realtime"),
        default="lockstep",
        help="lockstep: each tick waits for every live robot (default); realtime: fixed period",
    )
    parser.add_argument(
        "--tick-period",
        type=_positive_float,
        default=defaults.TICK_PERIOD,
        help=f"realtime: seconds per tick (default {defaults.TICK_PERIOD:g})",
    )
    parser.add_argument(
        "--step-timeout",
        type=_positive_float,
        default=defaults.STEP_TIMEOUT,
        help=f"lockstep: seconds to wait for the commands of a tick (default {defaults.STEP_TIMEOUT:g})",
    )
    parser.add_argument(
        "--join-timeout",
        type=_positive_float,
        default=defaults.JOIN_TIMEOUT,
        help=f"seconds to wait for agents to join (default {defaults.JOIN_TIMEOUT:g})",
    )
    parser.add_argument(
        "--rejoin-timeout",
        type=_positive_float,
        default=None,
        help="seconds a run whose every remaining robot is lost waits for an agent to rejoin "
        "(default: the join timeout)",
    )


def cmd_perf_flood(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import flood_benchmark

    result = flood_benchmark(args.robots, args.ticks, args.repeat, args.rate)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['robots']} robots, {result['ticks']} ticks, {result['repeat']} pairs: "
            f"{result['ticks_per_s_plain']:.1f} ticks/s plain, {result['ticks_per_s_flooded']:.1f} flooded at "
            f"{result['flood_rate']:.0f} bad commands/s (median of pair ratios {result['ratio_paired']:.2f}); "
            f"the world read {result['judged']:.0f}, dropped {result['dropped_unread']:.0f} unread"
        )
    return 0


def cmd_perf_lidar(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import lidar_benchmark

    result = lidar_benchmark(args.repeat, args.robots, seed=args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        scan, step, plan = result["scan_ms"], result["step_ms"], result["plan_ms"]
        print(
            f"one 360-beam scan (50 discs, 50 walls, a 1000 x 1000 map of {result['map_segments']} segments): "
            f"p50 {scan['p50']:.3f} ms, p99 {scan['p99']:.3f} ms\n"
            f"one world step with {result['robots']} lidar robots: p50 {step['p50']:.1f} ms, p99 {step['p99']:.1f} ms\n"
            f"one SOMA plan from a 360-beam scan ({result['plans']} plans of paper-lidar): p50 {plan['p50']:.3f} ms, "
            f"p99 {plan['p99']:.3f} ms"
        )
    return 0


def cmd_perf_planner(args: argparse.Namespace) -> int:
    from swarm.analysis.perf import planner_benchmark

    result = planner_benchmark(args.obstacles, args.repeat, seed=args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        ms = result["plan_ms"]
        print(
            f"{result['planner']} with {result['obstacles']} obstacles, {result['repeat']} plans: "
            f"p50 {ms['p50']:.3f} ms, p99 {ms['p99']:.3f} ms, mean {ms['mean']:.3f} ms"
        )
    return 0


def cmd_perf_swap(args: argparse.Namespace) -> int:
    from swarm.analysis.swap_bench import swap_benchmark

    for planner in _planner_list(args.planner):
        result = swap_benchmark(args.robots, planner, args.repeat, seed=args.seed)
        if args.json:
            print(json.dumps(result))
            continue
        runs = ", ".join(f"{r:.0f}" for r in result["robot_steps_per_s_runs"])
        print(
            f"{planner}: circle swap of {result['robots']} robots in-process, {result['outcome']} after "
            f"{result['ticks']} ticks: {result['robot_steps_per_s']:.0f} robot-steps/s (median of {runs}); "
            f"collisions {result['collisions_obstacle'] + result['collisions_robot']}, "
            f"min clearance {result['min_clearance']:.3f} m"
        )
    return 0


# -- parser --------------------------------------------------------------------------------------------------------


def _add_load_arguments(parser: argparse.ArgumentParser, *, robots: int) -> None:
    """The load of a lockstep benchmark over Zenoh (perf tick, perf world): how many robots, ticks, which scenario."""
    parser.add_argument("--robots", type=_positive_int, default=robots)
    parser.add_argument("--ticks", type=_positive_int, default=100)
    parser.add_argument("--step-timeout", type=_positive_float, default=10.0)
    parser.add_argument(
        "--scenario",
        metavar="FILE",
        help="run this scenario (scaled to --robots, at most --ticks) instead of the circle swap",
    )
    parser.add_argument("--json", action="store_true", help="print JSON")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="swarm", description="Swarm robots that flow like water: SOMA on an imaginary map.")
    verbs = parser.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    verbs.required = True

    bench = verbs.add_parser(
        "bench",
        help="Monte-Carlo runs of a scenario in-process (no network)",
        description="Run N seeded runs of SCENARIO on the pure core and summarise them.",
    )
    bench.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml)")
    bench.add_argument("--runs", type=_positive_int, default=20, help="number of runs (default 20)")
    bench.add_argument("--jobs", type=_positive_int, default=1, help="worker processes (default 1)")
    bench.add_argument(
        "--seed",
        type=_non_negative_int,
        default=None,
        help="first seed; run i uses seed+i (default: the scenario's seed)",
    )
    bench.add_argument(
        "--robots", type=_positive_int, default=None, help="scale the swarm to N robots (rule in docs/scenarios.md)"
    )
    bench.add_argument(
        "--moving-step", type=_positive_float, default=None, help="override every robot's moving step (m)"
    )
    bench.add_argument("--max-ticks", type=_positive_int, default=None, help="override the scenario's max ticks")
    bench.add_argument("--report", metavar="PATH", default=None, help="write the JSON report here")
    bench.add_argument(
        "--planner",
        default=None,
        help="drive every robot with this planner, or compare several: soma,orca,potential,greedy",
    )
    bench.add_argument("--quiet", action="store_true", help="no progress output")
    bench.add_argument(
        "--record",
        metavar="PATH",
        default=None,
        help="write a Rerun .rrd: all runs' trajectories overlaid (Fig. 7) and steps per run (Fig. 8)",
    )
    bench.set_defaults(func=cmd_bench)

    validate = verbs.add_parser(
        "validate", help="check scenario files", description="Parse and validate scenario files; one line per file."
    )
    validate.add_argument("scenarios", metavar="SCENARIO", nargs="+")
    validate.set_defaults(func=cmd_validate)

    run = verbs.add_parser(
        "run",
        help="a run over Zenoh: the world plus one agent process per robot",
        description="Start the world and one agent process per robot, wait for the end "
        "(every target caught or max ticks) and print the report.",
    )
    run.add_argument("scenario", metavar="SCENARIO")
    run.add_argument("--seed", type=_non_negative_int, default=None, help="run seed (default: the scenario's)")
    run.add_argument(
        "--robots", type=_positive_int, default=None, help="scale the swarm to N robots (rule in docs/scenarios.md)"
    )
    run.add_argument(
        "--planner", default=None, help="drive every robot with this planner (soma, orca, potential, greedy)"
    )
    run.add_argument("--moving-step", type=_positive_float, default=None, help="override every robot's moving step (m)")
    run.add_argument("--max-ticks", type=_positive_int, default=None)
    run.add_argument(
        "--listen", type=_endpoint, default=None, help="world endpoint (default: a free port on 127.0.0.1)"
    )
    run.add_argument("--run-id", type=_run_id, default=None, help="run id (default: a random one)")
    run.add_argument("--report", metavar="PATH", default=None, help="write the JSON report here")
    run.add_argument("--trajectories", action="store_true", help="include every robot's trajectory in the report")
    run.add_argument(
        "--external",
        metavar="ROBOT_ID",
        action="append",
        default=[],
        help="do not start an agent for this robot: an outside process joins it (repeatable)",
    )
    run.add_argument("--record", metavar="PATH", default=None, help="write the whole run to one Rerun .rrd file")
    run.add_argument("--viewer", action="store_true", help="with --record: also stream live to a spawned Rerun viewer")
    run.add_argument(
        "--map-every",
        type=_non_negative_int,
        default=None,
        help=f"with --record: log each robot's imaginary map every K ticks (0: never; default {defaults.MAP_EVERY})",
    )
    run.add_argument(
        "--map-robot",
        metavar="ID",
        type=_robot_id,
        default=None,
        help="with --record: the robot whose imaginary map the 3-D view shows (default: the first)",
    )
    _add_login_flags(run, "keep the run's credentials in this directory (default: a private one, removed at the end)")
    _add_timing_flags(run)
    run.set_defaults(func=cmd_run)

    record = verbs.add_parser(
        "record",
        help="record a run (any agents) to a Rerun .rrd",
        description="Subscribe to a run and write its ground truth and the robots' planning "
        "data (debug messages) to one .rrd file.",
    )
    record.add_argument("--connect", type=_endpoint, default=defaults.ENDPOINT)
    record.add_argument("--run-id", type=_run_id, default=defaults.RUN_ID)
    record.add_argument("--out", metavar="PATH", required=True, help="the .rrd file to write")
    record.add_argument("--join-timeout", type=_positive_float, default=defaults.JOIN_TIMEOUT)
    record.add_argument("--viewer", action="store_true", help="also stream live to a spawned viewer")
    record.add_argument(
        "--map-robot",
        metavar="ID",
        type=_robot_id,
        default=None,
        help="the robot whose imaginary map the 3-D view shows (default: the first)",
    )
    record.add_argument("--zenoh-config", metavar="FILE", default=None)
    _add_login_flags(record, "the recorder's credentials file (recorder.json of the run's credentials)")
    record.set_defaults(func=cmd_record)

    world = verbs.add_parser(
        "world",
        help="the world process alone (agents join it over Zenoh)",
        description="Own ground truth, step it, and serve it over Zenoh to agents that join.",
    )
    world.add_argument("scenario", metavar="SCENARIO")
    world.add_argument(
        "--listen", type=_endpoint, default=defaults.ENDPOINT, help=f"endpoint (default {defaults.ENDPOINT})"
    )
    world.add_argument(
        "--run-id",
        type=_run_id,
        default=defaults.RUN_ID,
        help=f"keys live under swarm/<run-id>/ (default {defaults.RUN_ID!r})",
    )
    world.add_argument("--seed", type=_non_negative_int, default=None)
    world.add_argument(
        "--robots", type=_positive_int, default=None, help="scale the swarm to N robots (rule in docs/scenarios.md)"
    )
    world.add_argument(
        "--planner", default=None, help="drive every robot with this planner (soma, orca, potential, greedy)"
    )
    world.add_argument("--moving-step", type=_positive_float, default=None)
    world.add_argument("--max-ticks", type=_positive_int, default=None)
    world.add_argument("--report", metavar="PATH", default=None, help="write the JSON report here at the end")
    world.add_argument("--trajectories", action="store_true", help="include trajectories in the report")
    world.add_argument("--zenoh-config", metavar="FILE", default=None, help="a Zenoh JSON5 config file to start from")
    _add_login_flags(world, "the run's credentials directory: every role's file is made there if missing")
    world.add_argument("--wait-for-recorder", action="store_true", help="do not start before a recorder has joined")
    world.add_argument(
        "--connect",
        type=_endpoint,
        action="append",
        default=[],
        help="also connect to this Zenoh node (a zenohd router, another world); repeatable",
    )
    world.add_argument(
        "--router",
        type=_endpoint,
        default=None,
        help="serve the run through this swarm router (given the run's credentials) and listen nowhere",
    )
    _add_timing_flags(world)
    world.set_defaults(func=cmd_world)

    router = verbs.add_parser(
        "router",
        help="a Zenoh router (no zenohd needed)",
        description="A Zenoh router opened from Python: agents and recorders on other machines connect to it, and "
        "so does the world (swarm world --router). With a run's credentials it admits only that run's users and "
        "applies the run's access rules to each.",
    )
    router.add_argument(
        "--listen",
        type=_endpoint,
        action="append",
        default=[],
        help="endpoint to listen on (default tcp/127.0.0.1:7447); repeatable",
    )
    router.add_argument(
        "--zenoh-config", metavar="FILE", default=None, help="a Zenoh JSON5 config (TLS, access control) to start from"
    )
    router.add_argument("--run-id", type=_run_id, default=defaults.RUN_ID, help="the run --credentials are for")
    router.add_argument(
        "--credentials",
        metavar="DIR",
        default=None,
        help="the run's credentials directory: only its users get in, each with its role's rights",
    )
    router.add_argument("--insecure", action="store_true", help="admit anyone who reaches it")
    router.set_defaults(func=cmd_router)

    ros2 = verbs.add_parser(
        "ros2",
        help="a robot driven by ROS 2 nodes over rmw_zenoh",
        description="Join a run as one robot's agent and expose it to ROS 2 nodes on rmw_zenoh: odom, goal_pose, "
        "obstacles (markers), scan (lidar robots), tf and clock out; cmd_vel in (docs/ros2.md).",
    )
    ros2.add_argument("--connect", type=_endpoint, required=True, help="the run's world endpoint")
    ros2.add_argument("--run-id", required=True)
    ros2.add_argument("--robot", required=True, help="the robot to drive")
    ros2.add_argument(
        "--ros-connect",
        type=_endpoint,
        default="tcp/127.0.0.1:7447",
        help="the ROS 2 side's Zenoh router (rmw_zenoh's default tcp/127.0.0.1:7447; swarm router works)",
    )
    ros2.add_argument("--namespace", default="", help="the robot's ROS namespace (default /<robot>)")
    ros2.add_argument("--ros-distro", choices=("jazzy", "humble"), default="jazzy", help="the wire layout to speak")
    ros2.add_argument("--domain", type=_non_negative_int, default=0, help="the ROS domain id (default 0)")
    ros2.add_argument("--cmd-vel", choices=("twist", "stamped"), default="twist", help="cmd_vel's message type")
    ros2.add_argument(
        "--wait", type=float, default=0.5, help="share of the step timeout to wait for a cmd_vel (default 0.5)"
    )
    ros2.add_argument("--join-timeout", type=_positive_float, default=defaults.JOIN_TIMEOUT)
    ros2.add_argument("--zenoh-config", metavar="FILE", default=None)
    _add_login_flags(ros2, "this robot's credentials file (from the run's credentials directory)")
    ros2.set_defaults(func=cmd_ros2)

    agent = verbs.add_parser(
        "agent",
        help="one robot's agent process",
        description="Join a run as one robot and drive it with its planner until the run ends.",
    )
    agent.add_argument("--connect", type=_endpoint, default=defaults.ENDPOINT, help="the world's endpoint")
    agent.add_argument("--run-id", type=_run_id, default=defaults.RUN_ID)
    agent.add_argument("--robot", required=True, help="robot id to drive")
    agent.add_argument(
        "--join-timeout",
        type=_positive_float,
        default=defaults.JOIN_TIMEOUT,
        help=f"seconds to find the world (default {defaults.JOIN_TIMEOUT:g})",
    )
    agent.add_argument("--zenoh-config", metavar="FILE", default=None)
    _add_login_flags(agent, "this robot's credentials file (robot-<id>.json of the run's credentials)")
    agent.add_argument(
        "--debug",
        action="store_true",
        help="attach planning data (population, waypoint, imaginary map) to each command, for recorders",
    )
    agent.add_argument(
        "--map-every",
        type=_non_negative_int,
        default=None,
        help=f"with --debug: send the imaginary map every K ticks (0: never; default {defaults.MAP_EVERY})",
    )
    agent.set_defaults(func=cmd_agent)

    template = verbs.add_parser(
        "template",
        help="the agent template that swarm run forks its agents from (not for direct use)",
        description="Import what agents need except Zenoh, then fork one agent (swarm agent ARGS) per JSON request "
        "read from the control socket; started by swarm run and swarm perf tick.",
    )
    template.add_argument("--control-fd", type=int, required=True, help="the launcher's socket (a file descriptor)")
    template.set_defaults(func=cmd_template)

    floor = verbs.add_parser(
        "floor",
        help="earliest catch any planner could achieve (space-time search)",
        description="Lower bound on steps: a space-time reachability sweep with perfect "
        "knowledge of every obstacle's motion (each robot alone, peers ignored).",
    )
    floor.add_argument("scenario", metavar="SCENARIO")
    floor.add_argument("--robot", default=None, help="only this robot id")
    floor.add_argument(
        "--robots", type=_positive_int, default=None, help="scale the swarm to N robots (rule in docs/scenarios.md)"
    )
    floor.add_argument(
        "--moving-step", type=_positive_float, default=None, help="override every robot's moving step (m)"
    )
    floor.add_argument("--max-ticks", type=_positive_int, default=None)
    floor.add_argument("--resolution", type=_positive_float, default=0.05, help="grid cell (m, default 0.05)")
    floor.add_argument("--report", metavar="PATH", default=None, help="write JSON here")
    floor.set_defaults(func=cmd_floor)

    perf = verbs.add_parser("perf", help="benchmarks (speed and memory)", description="Benchmarks.")
    perf_verbs = perf.add_subparsers(dest="perf_verb", metavar="WHAT", parser_class=_Parser)
    perf_verbs.required = True
    planner = perf_verbs.add_parser(
        "planner", help="time one SOMA plan", description="Time one plan of the SOMA planner (Table 3 parameters)."
    )
    planner.add_argument("--obstacles", type=_non_negative_int, default=10, help="obstacles in view (default 10)")
    planner.add_argument("--repeat", type=_positive_int, default=500, help="plans to time (default 500)")
    planner.add_argument("--seed", type=_non_negative_int, default=0)
    planner.add_argument("--json", action="store_true", help="print JSON")
    planner.set_defaults(func=cmd_perf_planner)
    swap = perf_verbs.add_parser(
        "swap",
        help="robot-steps per second of a circle swap in-process",
        description="N robots on a circle swap to the antipodes, run in-process on the pure core (one thread), "
        "each planner in turn: robot-steps per second (median of --repeat runs), collisions.",
    )
    swap.add_argument("--robots", type=_positive_int, default=100, help="robots on the circle (default 100)")
    swap.add_argument(
        "--planner", default="soma", help="planner, or several: soma,orca,potential,greedy (default soma)"
    )
    swap.add_argument("--repeat", type=_positive_int, default=3, help="runs per planner (default 3)")
    swap.add_argument("--seed", type=_non_negative_int, default=0)
    swap.add_argument("--json", action="store_true", help="print JSON lines")
    swap.set_defaults(func=cmd_perf_swap)
    lidar = perf_verbs.add_parser(
        "lidar",
        help="time a lidar scan, a world step with lidar robots, a SOMA plan from a scan",
        description="One 360-beam scan against 50 discs, 50 walls and the warehouse map (1000 x 1000 cells); one "
        "world step with N lidar robots in that world; one SOMA plan from a 360-beam scan (paper-lidar).",
    )
    lidar.add_argument("--robots", type=_positive_int, default=100, help="lidar robots in the world (default 100)")
    lidar.add_argument("--repeat", type=_positive_int, default=200, help="scans to time (default 200)")
    lidar.add_argument("--seed", type=_non_negative_int, default=0)
    lidar.add_argument("--json", action="store_true", help="print JSON")
    lidar.set_defaults(func=cmd_perf_lidar)
    tick = perf_verbs.add_parser(
        "tick",
        help="ticks per second of a lockstep run over Zenoh",
        description="World + one agent process per robot on loopback (circle-swap load): "
        "ticks/s, tick latency, start-up time and memory per robot.",
    )
    _add_load_arguments(tick, robots=10)
    tick.add_argument("--insecure", action="store_true", help="without credentials (to measure what they cost)")
    tick.add_argument(
        "--agent-start",
        choices=("fork", "spawn"),
        default="fork",
        help="fork agents from the agent template as swarm run does (default), or spawn each (to compare)",
    )
    tick.add_argument(
        "--planner",
        metavar="NAME",
        help="every robot's planner instead of the scenario's (greedy: what a tick costs with next to no planning)",
    )
    tick.set_defaults(func=cmd_perf_tick)
    world_perf = perf_verbs.add_parser(
        "world",
        help="the world's own capacity: ticks/s with one process answering for every robot",
        description="The real world process over Zenoh on loopback (an --insecure run: with credentials every robot "
        "is its own Zenoh user and may drive only itself, so one process could not join as all of them) and ONE "
        "load process that joins as all N robots and answers every sense at once with a waypoint (no planning): "
        "ticks/s, tick p50/p99, and the world's CPU time per robot per tick (every thread of the world process, "
        "from its first tick to its end).",
    )
    _add_load_arguments(world_perf, robots=100)
    world_perf.add_argument(
        "--spacing",
        type=_positive_float,
        metavar="METRES",
        help="robots at least this far apart along the circle (default 2.5: within their neighbours' sensor "
        "range; 6: each far from everybody)",
    )
    world_perf.add_argument(
        "--obstacles",
        type=_non_negative_int,
        default=0,
        metavar="N",
        help="N disc obstacles (0.4 m) beside the circle (default 0)",
    )
    world_perf.add_argument(
        "--walls",
        type=_non_negative_int,
        default=0,
        metavar="N",
        help="N walls (1.5 m long, 0.1 m thick) beside the circle (default 0)",
    )
    world_perf.set_defaults(func=cmd_perf_world)
    flood = perf_verbs.add_parser(
        "flood",
        help="tick rate of a run flooded with bad commands",
        description="An authenticated lockstep run (circle-swap load) with and without one process putting bad "
        "commands on a robot's key as fast as it can, in interleaved pairs: ticks/s, and what the world read.",
    )
    flood.add_argument("--robots", type=_positive_int, default=5)
    flood.add_argument("--ticks", type=_positive_int, default=300)
    flood.add_argument("--repeat", type=_positive_int, default=3, help="pairs of runs (plain, flooded)")
    flood.add_argument("--rate", type=float, default=0.0, help="bad commands a second (default 0: as fast as it can)")
    flood.add_argument("--json", action="store_true", help="print JSON")
    flood.set_defaults(func=cmd_perf_flood)
    rec = perf_verbs.add_parser(
        "record",
        help="cost of recording a run (time and file size)",
        description="swarm run of a circle-swap load (every robot plans every tick) without and with --record, "
        "in pairs: median wall times from launch to exit, the ticking phase alone, CPU, .rrd size.",
    )
    rec.add_argument("--robots", type=_positive_int, default=5)
    rec.add_argument("--ticks", type=_positive_int, default=200)
    rec.add_argument("--map-every", type=_non_negative_int, default=defaults.MAP_EVERY)
    rec.add_argument("--repeat", type=_positive_int, default=3, help="pairs of runs (plain, recorded), interleaved")
    rec.add_argument("--json", action="store_true")
    rec.set_defaults(func=cmd_perf_record)
    return parser


def _is_scenario_error(exc: Exception) -> bool:
    scenario = sys.modules.get("swarm.core.scenario")  # only a verb that imported it can raise one
    return scenario is not None and isinstance(exc, scenario.ScenarioError)


def main(argv: Sequence[str] | None = None, parser: argparse.ArgumentParser | None = None) -> int:
    parser = parser or build_parser()
    args = parser.parse_args(argv)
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


if __name__ == "__main__":
    code = main()
    if sys.argv[1:2] == ["record"]:
        # The recording and the Zenoh session are closed by now: skip the interpreter's teardown of numpy, pyarrow
        # and rerun, which a `swarm run --record` would otherwise wait for at its end.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
