"""``swarm perf world``: the world's own capacity. The real world process (``swarm world``, over Zenoh on loopback,
multicast scouting off, an ``--insecure`` run) with ONE load process (``swarm.agents.load_agent``) that joins as
every robot and answers each tick's ``sense`` messages at once with a waypoint, so no planner is in the way: the
ticks/s, the tick's latency, and the world's CPU time per robot and tick (every thread of the world process, from
its first tick to its end) are what the world itself costs."""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from swarm.analysis.perf import children_cpu_s, circle_swap_toml, recording_overhead

__all__ = ["world_benchmark", "world_record_benchmark"]


def world_benchmark(
    robots: int,
    ticks: int,
    *,
    step_timeout: float = 10.0,
    scenario_file: str | None = None,
    timeout: float = 600.0,
    spacing: float | None = None,
    obstacles: int = 0,
    walls: int = 0,
    record: str | None = None,
) -> dict[str, Any]:
    """One lockstep run of ``robots`` robots for ``ticks`` ticks (the circle swap, its robots ``spacing`` apart
    with ``obstacles`` discs and ``walls`` walls beside it, or ``scenario_file`` scaled to ``robots``), with a
    recorder (``swarm record``) writing ``record`` if given; RuntimeError when it does not end within ``timeout``
    seconds or writes no report. ``wall_s`` runs from launch to the last process's exit (the recorder's, if any)."""
    from swarm.process.children import spawn_child, stop_all
    from swarm.process.endpoints import free_port

    with tempfile.TemporaryDirectory(prefix="swarm-perf-world-") as tmp:
        if scenario_file is None:
            scenario = Path(tmp) / "circle.toml"
            scenario.write_text(circle_swap_toml(robots, ticks, spacing=spacing, obstacles=obstacles, walls=walls))
            load = []
        else:
            scenario, load = Path(scenario_file), ["--robots", str(robots), "--max-ticks", str(ticks)]
        report = Path(tmp) / "report.json"
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        python = [sys.executable, "-m"]
        world = spawn_child(
            [*python, "swarm.cli", "world", str(scenario), "--listen", endpoint, "--run-id", "perf-world"]
            + ["--report", str(report), "--step-timeout", repr(step_timeout), "--join-timeout", "120", "--insecure"]
            + load
            + (["--wait-for-recorder"] if record else [])
        )
        recorder = (
            spawn_child(
                [*python, "swarm.cli", "record", "--connect", endpoint, "--run-id", "perf-world", "--out", record]
                + ["--join-timeout", "120", "--insecure"]
            )
            if record
            else None
        )
        agents = spawn_child(
            [*python, "swarm.agents.load_agent", "--connect", endpoint, "--run-id", "perf-world"]
            + ["--join-timeout", "120", "--timeout", repr(timeout)]
        )
        launched = time.monotonic()
        try:
            world.wait(timeout=timeout)
            if recorder is not None:
                recorder.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise RuntimeError(f"the world or its recorder did not end within {timeout:g} s") from None
        finally:  # whatever happened (an interrupt too): no process outlives the benchmark
            stop_all([agents], grace=10.0)
            stop_all([world], grace=5.0)
            if recorder is not None:
                stop_all([recorder], grace=5.0)
        wall = time.monotonic() - launched
        try:
            data = json.loads(report.read_text())
        except (OSError, ValueError):
            raise RuntimeError(f"the world wrote no report (exit code {world.returncode})") from None
    timing, done = data["timing"], data["ticks"]
    cpu = data.get("ticking_cpu_s")
    robot_ticks = done * robots
    return {
        "scenario": "circle swap" if scenario_file is None else str(scenario_file),
        "spacing_m": spacing,
        "obstacles": obstacles if scenario_file is None else None,
        "walls": walls if scenario_file is None else None,
        "robots": robots,
        "ticks": done,
        "outcome": data["outcome"],
        "missed_ticks": sum(r["missed_ticks"] for r in data["robots"]),
        "ticks_per_s": timing["ticks_per_s"],
        "tick_ms": {k: timing["tick_ms"][k] for k in ("p50", "p99")} if timing["tick_ms"] else None,
        "world_cpu_us_per_robot_tick": cpu / robot_ticks * 1e6 if cpu is not None and robot_ticks else None,
        "tick_us_per_robot": timing["tick_ms"]["p50"] * 1e3 / robots if timing["tick_ms"] else None,
        "breakdown_ms": {
            "world_publish": timing["publish_ms"],
            "wait_for_commands": timing["wait_ms"],
            "world_step": timing["step_ms"],
        },
        "startup_s": data["startup_s"],
        "ticking_s": done / timing["ticks_per_s"] if timing["ticks_per_s"] else None,
        "wall_s": wall,
    }


def world_record_benchmark(robots: int, ticks: int, repeat: int = 3) -> dict[str, Any]:
    """The recorder's cost on the world's own load (:func:`world_benchmark`: one process answers for every robot,
    so a thousand robots fit on a small machine), without and with a recorder, ``repeat`` interleaved pairs. The
    load sends no planning data: the recording holds the world's ground truth (bodies, headings, trails, metrics)."""
    plain, recorded, sizes = [], [], []
    with tempfile.TemporaryDirectory(prefix="swarm-rec-world-") as tmp:
        for k in range(repeat):
            path = str(Path(tmp) / f"run{k}.rrd")
            for with_recording in (False, True) if k % 2 == 0 else (True, False):
                cpu_before = children_cpu_s()
                run = world_benchmark(robots, ticks, record=path if with_recording else None)
                run["cpu_s"] = children_cpu_s() - cpu_before
                (recorded if with_recording else plain).append(run)
                if with_recording:
                    sizes.append(Path(path).stat().st_size)
    head = {"robots": robots, "ticks": ticks, "load": "world", "map_every": None, "repeat": repeat}
    return recording_overhead(head, plain, recorded, sizes)
