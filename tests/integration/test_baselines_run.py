"""The baselines through the swarm command: a planner comparison, an ORCA agent process over Zenoh."""

import json
import subprocess

from tests.support.procs import ROOT, SCENARIOS, spawn, stop, swarm_command


def test_bench_compares_planners(tmp_path):
    report = tmp_path / "cmp.json"
    result = subprocess.run(
        swarm_command()
        + [
            "bench",
            str(SCENARIOS / "crossing.toml"),
            "--planner",
            "soma,greedy",
            "--runs",
            "2",
            "--quiet",
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert (
        lines[1].split()[0] == "planner"
        and any(line.startswith("soma") for line in lines)
        and any(line.startswith("greedy") for line in lines)
    )
    data = json.loads(report.read_text())
    assert set(data["planners"]) == {"soma", "greedy"} and data["planners"]["greedy"]["collisions_robot"] > 0


def test_an_orca_agent_process_over_zenoh(tmp_path):
    report = tmp_path / "run.json"
    run = spawn(["run", str(ROOT / "tests" / "scenarios" / "three.toml"), "--planner", "orca", "--report", str(report)])
    try:
        assert run.wait(timeout=120) == 0
    finally:
        stop(run)
    data = json.loads(report.read_text())
    assert data["outcome"] == "caught" and data["collisions"] == {"obstacle": 0, "robot": 0}
