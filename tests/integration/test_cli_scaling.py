"""swarm bench --robots through the swarm command."""

import json
import subprocess

from tests.support.procs import ROOT, SCENARIOS, swarm_command


def test_bench_with_robots_flag(tmp_path):
    report = tmp_path / "b.json"
    result = subprocess.run(
        swarm_command()
        + [
            "bench",
            str(SCENARIOS / "paper.toml"),
            "--robots",
            "3",
            "--runs",
            "1",
            "--moving-step",
            "0.4",
            "--quiet",
            "--report",
            str(report),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert result.returncode == 0, result.stderr
    assert len(json.loads(report.read_text())["per_run"][0]["robots"]) == 3
