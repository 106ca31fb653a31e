"""Benchmarks (``swarm perf …``): speed targets are measured here, never asserted in unit tests."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from swarm.contracts import Observation, RobotBody, Sensed
from swarm.core.circle_swap import ring_swap_toml
from swarm.core.seeding import robot_rng
from swarm.planning.planners import make_planner
from swarm.planning.planners.soma import SomaParams

__all__ = ["circle_swap_toml", "percentiles_ms", "planner_benchmark"]


def percentiles_ms(seconds: list[float] | np.ndarray) -> dict[str, float]:
    ms = np.asarray(seconds, dtype=float) * 1e3
    return {"p50": float(np.percentile(ms, 50)), "p99": float(np.percentile(ms, 99)), "mean": float(ms.mean())}


def planner_benchmark(obstacles: int = 10, repeat: int = 500, seed: int = 0, planner: str = "soma") -> dict[str, Any]:
    """Time one plan of a robot (paper sizes: radius 0.8 m, sensor 3.5 m, step 0.3 m) with ``obstacles`` in view.

    The obstacles sit at random places within sensor range (seeded), none overlapping the robot, the target
    34 m away; every call is a full ``plan()`` as an agent makes it (memory, velocity estimates, SOMA).
    """
    rng = np.random.default_rng(seed)
    body = RobotBody("bench", radius=0.8, moving_step=0.3, dt=1.0, bounds=(-100.0, -100.0, 100.0, 100.0))
    radii = rng.uniform(0.3, 1.0, obstacles)
    # surface within 3.5 m of the robot's centre, clearance at least 0.2 m from the robot's surface
    distance = rng.uniform(0.8 + radii + 0.2, 3.5 + radii)
    angle = rng.uniform(0.0, 2 * np.pi, obstacles)
    positions = np.stack([distance * np.cos(angle), distance * np.sin(angle)], axis=1)
    sensed = Sensed(tuple(f"o{k}" for k in range(obstacles)), positions, radii)
    planner_obj = make_planner(body, planner, SomaParams(), robot_rng(seed, "bench"))
    here = np.zeros(2)
    target = np.array([24.0, 24.0])
    warmup = min(50, repeat)
    times = []
    for tick in range(repeat + warmup):
        observation = Observation(tick, float(tick), "bench", here, target, sensed)
        started = time.perf_counter()
        planner_obj.plan(observation)
        elapsed = time.perf_counter() - started
        if tick >= warmup:
            times.append(elapsed)
    return {"planner": planner, "obstacles": obstacles, "repeat": repeat, "plan_ms": percentiles_ms(times)}


def circle_swap_toml(
    robots: int,
    ticks: int,
    radius_m: float = 0.5,
    step: float = 0.3,
    *,
    spacing: float | None = None,
    obstacles: int = 0,
    walls: int = 0,
) -> str:
    """N robots on a circle, each with its own target at the antipode; the circle is wide enough that nobody
    arrives within ``ticks``, so every robot plans on every tick (steady load). ``spacing``: robots at least this
    far apart along the circle (default 2·radius + 1.5 m: each within its neighbours' sensor range);
    ``obstacles``: that many discs of 0.4 m, 4 m inside or outside the circle at seeded random angles; ``walls``:
    that many walls (1.5 m long, 0.1 m thick, across the circle's radius) as far inside or outside it."""
    pitch = 2 * radius_m + 1.5 if spacing is None else spacing
    ring = max(8.0, robots * pitch / (2 * np.pi), step * ticks / 2 + 2.0)
    text = ring_swap_toml("perf-circle", robots, ring, ticks, radius_m=radius_m, step=step)
    rng = np.random.default_rng(0)
    for k in range(obstacles):
        angle, off = rng.uniform(0, 2 * np.pi), ring + rng.choice([-4.0, 4.0])
        x, y = float(off * np.cos(angle)), float(off * np.sin(angle))
        text += f'[[obstacles]]\nid = "o{k}"\nstart = [{x!r}, {y!r}]\nradius = 0.4\n'
    for k in range(walls):
        angle, off = rng.uniform(0, 2 * np.pi), ring + rng.choice([-4.0, 4.0])
        ends = [[float(r * np.cos(angle)), float(r * np.sin(angle))] for r in (off - 0.75, off + 0.75)]
        text += f'[[obstacles]]\nid = "w{k}"\nshape = "wall"\npoints = {ends!r}\nthickness = 0.1\n'
    return text


PSS_EVERY = 5.0  # seconds between two PSS sweeps of a tick benchmark's agents


def _peak_rss_mb(pid: int) -> float | None:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def pss_mb(pid: int) -> float | None:
    """A process's proportional set size (its private pages plus its share of each page it shares), in MiB."""
    try:
        for line in open(f"/proc/{pid}/smaps_rollup"):
            if line.startswith("Pss:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def _cores() -> int:
    import os

    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def plan_floor(scenario_file: str | Path, robots: int | None, ticks: int, planner: str | None = None) -> dict[str, Any]:
    """The tick a machine could reach if agents cost only their plans: one robot of the run's own scenario (its
    first; with ``planner``, every robot's planner replaced as the run replaces it) planned in this process for up to
    ``ticks`` ticks (capped at 200), the others driven straight at their targets (greedy: nearly free) so that the
    timed robot sees the peers it would; robots × its plan p50 / cores (or / robots, when fewer)."""
    from swarm.core.episode import build_planners, command_of
    from swarm.core.scaling import scale_robots
    from swarm.core.scenario import load_scenario
    from swarm.core.simulation import World
    from swarm.planning.planners.greedy import GreedyParams

    scenario = load_scenario(scenario_file)
    if planner is not None:
        scenario = scenario.with_planner(planner)
    if robots is not None and robots != len(scenario.robots):
        scenario = scale_robots(scenario, robots)
    world = World(scenario)
    timed = scenario.robots[0].id
    planners = build_planners(scenario, scenario.seed)
    for spec in scenario.robots[1:]:
        planners[spec.id] = make_planner(scenario.body(spec), "greedy", GreedyParams(), None)
    times = []
    for _ in range(min(ticks, 200)):
        if world.done:
            break
        commands = {}
        for i, rid in enumerate(world.robot_ids):
            if not world.active[i]:
                continue
            observation = world.observe(rid)
            started = time.perf_counter()
            plan = planners[rid].plan(observation)
            if rid == timed:
                times.append(time.perf_counter() - started)
            commands[rid] = command_of(plan)
        world.step(commands)
    plan_ms = percentiles_ms(times)
    count, cores = len(scenario.robots), _cores()
    return {
        "robot": timed,
        "plans": len(times),
        "plan_ms": plan_ms,
        "cores": cores,
        "floor_ms": count * plan_ms["p50"] / min(cores, count),
    }


def tick_benchmark(
    robots: int,
    ticks: int,
    step_timeout: float = 10.0,
    insecure: bool = False,
    scenario_file: str | None = None,
    agent_start: str = "fork",
    planner: str | None = None,
) -> dict[str, Any]:
    """A lockstep run over Zenoh on loopback, started as ``swarm run`` starts one (swarm.process.launcher.Run: agents
    forked from the agent template unless ``agent_start="spawn"``): world + one agent process per robot,
    circle-swap load (or ``scenario_file`` scaled to ``robots`` by ``--robots``, for ``ticks`` ticks at most), every
    robot's planner replaced by ``planner`` if given (``greedy``: what a tick costs with next to no planning);
    logged in with the run's credentials (as every run is by default) unless ``insecure``. Before the run, the
    floor (:func:`plan_floor`) on the same load."""
    import tempfile

    from swarm.process.launcher import Run
    from swarm.process.options import RunOptions, ScenarioFacts, ScenarioOverrides, Timing

    with tempfile.TemporaryDirectory(prefix="swarm-perf-") as tmp:
        if scenario_file is None:
            scenario = Path(tmp) / "circle.toml"
            scenario.write_text(circle_swap_toml(robots, ticks))
            robot_ids, overrides = [f"r{k}" for k in range(robots)], ScenarioOverrides(planner=planner)
        else:
            from swarm.core.scaling import scale_robots
            from swarm.core.scenario import load_scenario

            scenario = Path(scenario_file)
            robot_ids = [r.id for r in scale_robots(load_scenario(scenario), robots).robots]
            overrides = ScenarioOverrides(planner=planner, robots=robots, max_ticks=ticks)
        floor = plan_floor(scenario, robots if scenario_file else None, ticks, planner)
        options = RunOptions(
            scenario=str(scenario),
            overrides=overrides,
            timing=Timing(step_timeout=step_timeout, join_timeout=120.0),
            report=str(Path(tmp) / "report.json"),
            run_id="perf",
            insecure=insecure,
            agent_start=agent_start,
        )
        facts = ScenarioFacts(tuple(robot_ids), max_ticks=ticks)
        peaks: dict[int, float] = {}
        pss: dict[int, float] = {}
        world_peak = [0.0]
        next_rss, next_pss = [0.0], [time.monotonic() + 0.5]

        # the benchmark must not load the machine it measures: a PSS sweep walks every agent's page tables (measured:
        # 7 % of both cores at 100 agents when taken every second), and VmHWM is a peak already
        def sample() -> None:
            now = time.monotonic()
            if now >= next_rss[0]:
                next_rss[0] = now + 1.0
                for p in run.agents.values():
                    rss = _peak_rss_mb(p.pid)
                    if rss is not None:
                        peaks[p.pid] = max(peaks.get(p.pid, 0.0), rss)
                world_peak[0] = max(world_peak[0], _peak_rss_mb(run.world.pid) or 0.0)
            if now >= next_pss[0]:
                for p in run.agents.values():
                    value = pss_mb(p.pid)
                    if value is not None:
                        pss[p.pid] = max(pss.get(p.pid, 0.0), value)
                next_pss[0] = time.monotonic() + PSS_EVERY

        children_before = _children_cpu_s()
        with Run(options, facts) as run:
            run.start()
            launched = run.launched_epoch
            run.wait_for_world(lambda: False, on_poll=sample, budget=240 + ticks * step_timeout)
            finished = time.time()
            run.wait_for_the_rest()
            code, data = run.world.returncode, run.report()
        cpu_s = _children_cpu_s() - children_before  # every process of the run, reaped
        if data is None:
            raise RuntimeError(f"the world wrote no report (exit code {code})")
    timing = data["timing"]
    rss, pss_values = list(peaks.values()), list(pss.values())
    tick_ms = {k: timing["tick_ms"][k] for k in ("p50", "p99")} if timing["tick_ms"] else None
    return {
        "scenario": "circle swap" if scenario_file is None else str(scenario_file),
        "planner": planner,
        "robots": robots,
        "agent_start": agent_start,
        "ticks": data["ticks"],
        "outcome": data["outcome"],
        "missed_ticks": sum(r["missed_ticks"] for r in data["robots"]),
        "absent": sum(r["status"] == "absent" for r in data["robots"]),  # never joined: the run went on without
        "ticks_per_s": timing["ticks_per_s"],
        "tick_ms": tick_ms,
        "floor": floor,
        "tick_over_floor": tick_ms["p50"] / floor["floor_ms"] if tick_ms and floor["floor_ms"] else None,
        # the agents' own plans in the run against the same plan alone: what sharing the cores and caches with 100
        # processes costs the plan itself, before any message is counted
        "run_plan_over_alone": _ratio(timing["agent_plan_ms"], floor["plan_ms"]),
        **_phases(data, launched),
        "rss_mb_per_robot": max(rss) if rss else None,
        "rss_mb_per_robot_mean": float(np.mean(rss)) if rss else None,
        "pss_mb_per_robot": {"median": float(np.median(pss_values)), "max": max(pss_values)} if pss_values else None,
        "world_rss_mb": world_peak[0] or None,
        "wall_s": finished - launched,
        "cpu_s": cpu_s,
        "run_s": data["wall_s"],
        "breakdown_ms": {
            "world_publish": timing["publish_ms"],
            "wait_for_commands": timing["wait_ms"],
            "world_step": timing["step_ms"],
            "agent_plan": timing["agent_plan_ms"],
        },
    }


def _ratio(run: dict[str, float] | None, alone: dict[str, float] | None) -> float | None:
    if not run or not alone or not alone.get("p50"):
        return None
    return run["p50"] / alone["p50"]


def _phases(report: dict[str, Any], launched: float) -> dict[str, float | None]:
    """From a world's report: launch (epoch seconds) to the first tick, and the ticking itself."""
    first, per_s = report.get("first_tick_epoch"), report["timing"]["ticks_per_s"]
    return {
        "startup_s": (first - launched) if first else None,
        "ticking_s": (report["ticks"] / per_s) if per_s else None,
    }


def _children_cpu_s() -> float:
    import resource

    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _timed_run(scenario: str, workdir: str, record: str | None, map_every: int) -> dict[str, Any]:
    """One ``swarm run`` as a user types it, timed from launch to exit (CPU: the launcher and all its children)."""
    import json
    import subprocess
    import sys
    from pathlib import Path

    report = Path(workdir) / "report.json"
    command = [sys.executable, "-m", "swarm.cli", "run", scenario, "--report", str(report)]
    if record:
        command += ["--record", record, "--map-every", str(map_every)]
    cpu_before, launched, started = _children_cpu_s(), time.time(), time.perf_counter()
    try:
        finished = subprocess.run(
            command, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, timeout=600
        )
    except subprocess.TimeoutExpired:
        raise RuntimeError("a benchmark run did not finish within 600 s") from None
    wall = time.perf_counter() - started
    if finished.returncode != 0:
        last = (finished.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"swarm run exited with code {finished.returncode}: {last}")
    data = json.loads(report.read_text())
    return {
        "wall_s": wall,
        "cpu_s": _children_cpu_s() - cpu_before,
        "ticks_per_s": data["timing"]["ticks_per_s"],
        **_phases(data, launched),
    }


def record_benchmark(robots: int = 5, ticks: int = 200, map_every: int = 20, repeat: int = 3) -> dict[str, Any]:
    """``swarm run`` of a circle-swap load without and with ``--record``, ``repeat`` pairs back to back (which one
    goes first alternates, so whatever the first run of a pair leaves behind weighs on both): median wall times
    (launch to exit, what the user waits for), their ratio, the ticking phase alone, CPU, size."""
    import os
    import tempfile

    plain, recorded, sizes = [], [], []
    with tempfile.TemporaryDirectory(prefix="swarm-rec-") as tmp:
        scenario = os.path.join(tmp, "circle.toml")
        with open(scenario, "w", encoding="utf-8") as f:
            f.write(circle_swap_toml(robots, ticks))
        for k in range(repeat):
            path = os.path.join(tmp, f"run{k}.rrd")
            for with_recording in (False, True) if k % 2 == 0 else (True, False):
                if with_recording:
                    recorded.append(_timed_run(scenario, tmp, path, map_every))
                    sizes.append(os.path.getsize(path))
                else:
                    plain.append(_timed_run(scenario, tmp, None, map_every))

    def median(runs, key):
        values = [r[key] for r in runs if r[key] is not None]
        return float(np.median(values)) if values else None

    out = {"robots": robots, "ticks": ticks, "map_every": map_every, "repeat": repeat}
    for key in ("wall_s", "startup_s", "ticking_s", "ticks_per_s", "cpu_s"):
        out[f"{key}_plain"] = median(plain, key)
        out[f"{key}_recorded"] = median(recorded, key)
    out["wall_overhead"] = out["wall_s_recorded"] / out["wall_s_plain"] - 1.0
    out["ticking_overhead"] = out["ticking_s_recorded"] / out["ticking_s_plain"] - 1.0
    out["cpu_overhead"] = out["cpu_s_recorded"] / out["cpu_s_plain"] - 1.0
    # each pair ran back to back, so its ratio cancels the drift of a shared machine between pairs
    out["wall_overhead_paired"] = float(np.median([r["wall_s"] / p["wall_s"] for p, r in zip(plain, recorded)])) - 1.0
    out["wall_s_each"] = {
        "plain": [round(r["wall_s"], 3) for r in plain],
        "recorded": [round(r["wall_s"], 3) for r in recorded],
    }
    out["rrd_mb"] = sizes[-1] / 2**20
    return out


def flood_benchmark(robots: int = 5, ticks: int = 300, repeat: int = 3, rate: float = 0.0) -> dict[str, Any]:
    """The tick rate of an authenticated lockstep run (circle-swap load) with and without one process flooding a
    robot's command key with bad commands (``rate`` a second; 0: as fast as it can), in interleaved pairs; medians
    and the median of the pairs' ratios. The flooded robot is one nobody drives (the flooder holds the credentials
    of an absent robot)."""
    import json
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    from swarm.process.children import spawn_child, stop_all
    from swarm.process.credentials import ensure_credentials, role_file, run_users
    from swarm.process.endpoints import free_port
    from swarm.protocol.access import robot_user

    python = [sys.executable, "-m", "swarm.cli"]
    flooded_robot = f"r{robots}"

    def one(flooded: bool, folder: Path, k: int) -> dict[str, Any]:
        scenario = folder / "circle.toml"
        scenario.write_text(circle_swap_toml(robots + 1, ticks))
        run_id, endpoint, report = f"flood{k}", f"tcp/127.0.0.1:{free_port()}", folder / f"report{k}.json"
        credentials = folder / f"credentials{k}"
        ensure_credentials(credentials, run_id, run_users([f"r{i}" for i in range(robots + 1)]))
        run = spawn_child(
            python
            + [
                "run",
                str(scenario),
                "--listen",
                endpoint,
                "--run-id",
                run_id,
                "--external",
                flooded_robot,
                "--join-timeout",
                "3",
                "--credentials",
                str(credentials),
                "--report",
                str(report),
            ]
        )
        flooder = None
        if flooded:
            login = str(role_file(credentials, robot_user(flooded_robot)))
            flooder = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "swarm.process.flood",
                    endpoint,
                    run_id,
                    flooded_robot,
                    login,
                    "600",
                    repr(rate),
                ],
                stdout=subprocess.PIPE,
                stderr=subprocess.DEVNULL,
                text=True,
            )
        try:
            run.wait(timeout=600)
            load = json.loads(flooder.communicate(timeout=60)[0]) if flooder else {"rate": 0.0, "sent": 0}
        finally:
            stop_all([run] + ([flooder] if flooder else []), grace=5.0)
        data = json.loads(report.read_text())
        return {
            "ticks_per_s": data["timing"]["ticks_per_s"],
            "flood_rate": load["rate"],
            "flood_sent": load["sent"],
            "dropped_unread": data["inputs_dropped_unread"],
            "judged": data["errors_sent"],
        }

    plain, flooded = [], []
    with tempfile.TemporaryDirectory(prefix="swarm-flood-") as tmp:
        for k in range(repeat):
            order = (False, True) if k % 2 == 0 else (True, False)
            for flag in order:
                (flooded if flag else plain).append(one(flag, Path(tmp), 2 * k + order.index(flag)))
    median = lambda values: float(np.median(values))  # noqa: E731
    return {
        "robots": robots,
        "ticks": ticks,
        "repeat": repeat,
        "rate_asked": rate,
        "ticks_per_s_plain": median([r["ticks_per_s"] for r in plain]),
        "ticks_per_s_flooded": median([r["ticks_per_s"] for r in flooded]),
        "ratio_paired": median([f["ticks_per_s"] / p["ticks_per_s"] for p, f in zip(plain, flooded)]),
        "flood_rate": median([r["flood_rate"] for r in flooded]),
        "flood_sent": median([r["flood_sent"] for r in flooded]),
        "dropped_unread": median([r["dropped_unread"] for r in flooded]),
        "judged": median([r["judged"] for r in flooded]),
    }


def lidar_world_toml(robots: int, discs: int, walls: int, seed: int = 0) -> str:
    """The warehouse map (1000 × 1000 cells) with ``discs`` disc obstacles, ``walls`` wall segments and ``robots``
    360-beam lidar robots (10 m range), placed at seeded random free places."""
    from swarm.geometry.map_files import load_occupancy_map

    maps = Path(__file__).resolve().parents[2] / "scenarios" / "maps"
    occupancy = load_occupancy_map(maps / "warehouse.yaml")
    rng = np.random.default_rng(seed)

    def free(count: int, clearance: float) -> np.ndarray:
        points = np.zeros((0, 2))
        while len(points) < count:
            candidates = rng.uniform(1.0, 49.0, (4 * count, 2))
            keep = occupancy.distance_at(candidates) > clearance
            points = np.vstack([points, candidates[keep]])[:count]
        return points

    lines = [f'map = "{(maps / "warehouse.yaml").as_posix()}"', "max_ticks = 100000", ""]
    for k, (x, y) in enumerate(free(discs, 0.6)):
        lines += ["[[obstacles]]", f'id = "d{k}"', f"start = [{x:.3f}, {y:.3f}]", "radius = 0.3", ""]
    for k, (x, y) in enumerate(free(walls, 2.0)):
        angle = rng.uniform(0, np.pi)
        dx, dy = np.cos(angle), np.sin(angle)
        points = f"[[{x - dx:.3f}, {y - dy:.3f}], [{x + dx:.3f}, {y + dy:.3f}]]"
        lines += ["[[obstacles]]", f'id = "w{k}"', 'shape = "wall"', f"points = {points}", "thickness = 0.1", ""]
    for k, (x, y) in enumerate(free(robots, 0.6)):
        lines += [
            "[[robots]]",
            f'id = "r{k}"',
            f"start = [{x:.3f}, {y:.3f}]",
            "radius = 0.25",
            "sensor_range = 10.0",
            "moving_step = 0.3",
            'sensor = { kind = "lidar", beams = 360 }',
            "",
        ]
    return "\n".join(lines)


def lidar_benchmark(repeat: int = 200, robots: int = 100, seed: int = 0) -> dict[str, Any]:
    """The three lidar targets of issue 15, in one process: one 360-beam scan against 50 discs + 50 walls + the
    warehouse map (1000 × 1000 cells); one world step with ``robots`` lidar robots in that world (every robot holds
    still, so the state stays the same and every step costs the same: sensing, scans, collisions); one SOMA plan
    from a 360-beam scan (the paper's scenario seen through a lidar, every tick of a run replayed)."""
    from swarm.core.episode import build_planners
    from swarm.core.scenario import load_scenario, parse_scenario
    from swarm.core.simulation import World

    scenario = parse_scenario(lidar_world_toml(robots, 50, 50, seed), source="<perf lidar>")
    world = World(scenario)
    scan_times = []
    for _ in range(repeat):
        started = time.perf_counter()
        world._scan([0], world.obstacle_positions)
        scan_times.append(time.perf_counter() - started)
    hold = {rid: world.robot_positions[i].copy() for i, rid in enumerate(world.robot_ids)}
    step_times = []
    for _ in range(max(10, repeat // 10)):
        started = time.perf_counter()
        world.step(hold)
        step_times.append(time.perf_counter() - started)

    paper = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "paper-lidar.toml")
    replay, observations = World(paper), []
    planner = build_planners(paper, paper.seed)["r0"]
    while not replay.done:
        observation = replay.observe("r0")
        observations.append(observation)
        replay.step({"r0": planner.plan(observation).waypoint})
    plan_times = []
    planner = build_planners(paper, paper.seed)["r0"]
    for observation in observations:
        started = time.perf_counter()
        planner.plan(observation)
        plan_times.append(time.perf_counter() - started)
    return {
        "scan_ms": percentiles_ms(scan_times),
        "step_ms": percentiles_ms(step_times),
        "robots": robots,
        "plan_ms": percentiles_ms(plan_times),
        "plans": len(plan_times),
        "map_segments": len(scenario.map.segments),
    }
