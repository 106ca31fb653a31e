"""``swarm.run(..., processes=True)``: world and agent processes over Zenoh, the same Result as in-process, the same
trajectories (lockstep), and a planner of one's own imported by every agent process."""

import numpy as np

import swarm
from tests.support.procs import SCENARIOS


def test_a_process_run_gives_the_in_process_result(tmp_path):
    over_zenoh = swarm.run(SCENARIOS / "paper.toml", seed=3, robots=3, processes=True, workdir=tmp_path, timeout=120)
    in_process = swarm.run(SCENARIOS / "paper.toml", seed=3, robots=3)
    assert type(over_zenoh) is type(in_process) is swarm.Result
    assert (over_zenoh.outcome, over_zenoh.ticks, over_zenoh.seed) == (in_process.outcome, in_process.ticks, 3)
    assert over_zenoh.trajectories.keys() == in_process.trajectories.keys() == {"r0", "r1", "r2"}
    for robot, path in in_process.trajectories.items():
        assert over_zenoh.trajectories[robot].tobytes() == path.tobytes(), robot
    assert over_zenoh.robots == in_process.robots
    assert over_zenoh.report["mode"] == "lockstep" and "run" in over_zenoh.logs


def test_a_loaded_scenario_keeps_its_overrides_in_a_process_run(tmp_path):
    scenario = swarm.load(SCENARIOS / "paper.toml", robots=2, moving_step=0.4)
    result = swarm.run(scenario, processes=True, workdir=tmp_path, timeout=120)
    assert sorted(result.robots) == ["r0", "r1"]
    assert result.trajectories["r0"].tobytes() == swarm.run(scenario).trajectories["r0"].tobytes()


def test_a_plugin_planner_runs_in_every_agent_process(tmp_path):
    name = "examples.my_planner:Sidestep"
    result = swarm.run(SCENARIOS / "paper.toml", planner=name, robots=3, processes=True, workdir=tmp_path, timeout=120)
    result.assert_caught().assert_no_collision()
    assert result.ticks == swarm.run(SCENARIOS / "paper.toml", planner=name, robots=3).ticks
    assert len({record["pid"] for record in result.report["robots"]}) == 3  # one process per robot


def test_a_scenario_given_as_text_runs_in_processes(tmp_path):
    text = (SCENARIOS / "paper.toml").read_text()
    result = swarm.run(text, processes=True, workdir=tmp_path, timeout=120, max_ticks=30)
    assert result.outcome == "timeout" and result.ticks == 30


def test_one_seed_gives_the_same_noisy_run_over_zenoh_as_in_process(tmp_path):
    noisy = SCENARIOS.parent / "tests" / "scenarios" / "noisy.toml"
    over_zenoh = swarm.run(noisy, seed=9, max_ticks=40, processes=True, workdir=tmp_path, timeout=120)
    in_process = swarm.run(noisy, seed=9, max_ticks=40)
    for robot, path in in_process.trajectories.items():
        assert over_zenoh.trajectories[robot].tobytes() == path.tobytes(), robot


def test_a_slow_plan_keeps_its_agents_link_and_join(tmp_path):
    """A first plan of 3 s, the GIL held all along (longer than Zenoh's 1 s lease), in lockstep with a 5 s step
    timeout: every agent keeps its session and its join, and no tick is missed."""
    three = SCENARIOS.parent / "tests" / "scenarios" / "three.toml"
    result = swarm.run(
        three, planner="tests.support.slow_planner:Busy", step_timeout=5.0, max_ticks=4, processes=True,
        workdir=tmp_path, timeout=120,
    )  # fmt: skip
    assert result.outcome == "timeout" and result.ticks == 4
    for record in result.report["robots"]:
        assert record["joins"] == 1 and record["lost_at"] == [] and record["missed_ticks"] == 0, record
    assert result.report["timing"]["tick_ms"]["p99"] > 2500  # the slow plan was waited for, not skipped


def test_a_swarm_agent_of_ones_own_drives_its_robot_over_zenoh(tmp_path):
    import sys

    command = [sys.executable, "tests/support/straight_agent.py", "--connect", "{connect}", "--run-id", "{run_id}"]
    command += ["--robot", "{robot}", "--credentials", "{credentials}", "--debug"]
    three = SCENARIOS.parent / "tests" / "scenarios" / "three.toml"
    result = swarm.run(three, processes=True, agents={"b": command}, workdir=tmp_path, timeout=120)
    result.assert_caught("b")
    b = next(r for r in result.report["robots"] if r["id"] == "b")
    assert b["agent"] == "StraightAgent" and b["joins"] == 1 and b["missed_ticks"] == 0
    # straight for the target at a full step a tick, as written (b's way is clear)
    step = swarm.load(three).robot("b").moving_step
    moves = np.hypot(*np.diff(result.trajectories["b"][: result.robots["b"].catch_tick], axis=0).T)
    assert np.allclose(moves[:-1], step)


def test_an_in_process_run_records_what_swarm_record_would(tmp_path):
    import os
    import subprocess

    from swarm.recording.stream import rerun_executable

    rrd = tmp_path / "paper.rrd"
    result = swarm.run(SCENARIOS / "paper.toml", max_ticks=40, record=rrd)
    assert result.ticks == 40 and rrd.stat().st_size > 10_000
    env = {**os.environ, "HOME": str(tmp_path), "XDG_CONFIG_HOME": str(tmp_path), "XDG_DATA_HOME": str(tmp_path)}
    run = [rerun_executable(), "rrd", "stats", str(rrd)]
    stats = subprocess.run(run, capture_output=True, text=True, timeout=60, env=env)
    assert stats.returncode == 0, stats.stderr
    for entity in ("/world/obstacles", "/world/robots/bodies", "/world/trails", "/events"):
        assert entity in stats.stdout, (entity, stats.stdout[-2000:])
    verify = subprocess.run(
        [rerun_executable(), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=60, env=env
    )
    assert verify.returncode == 0, verify.stderr
