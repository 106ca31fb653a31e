"""Bad scenario files and flags through the swarm command: one line, no traceback."""

import subprocess

import pytest

from tests.support.procs import ROOT, SCENARIOS, swarm_command

BAD = sorted((ROOT / "tests" / "bad_scenarios").glob("*.toml"))


def test_cli_subprocess_bad_file_and_missing_file(tmp_path):
    bad = BAD[0]
    for target in (bad, tmp_path / "missing.toml", tmp_path):
        result = subprocess.run(
            swarm_command() + ["bench", str(target), "--runs", "1"],
            capture_output=True,
            text=True,
            timeout=60,
            cwd=ROOT,
        )
        assert result.returncode == 2
        assert "Traceback" not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr


@pytest.mark.parametrize(
    "flags",
    [
        ["--runs", "0"],
        ["--runs", "many"],
        ["--moving-step", "-1"],
        ["--moving-step", "nan"],
        ["--jobs", "0"],
        ["--bogus"],
    ],
)
def test_bad_flags_one_line(flags):
    result = subprocess.run(
        swarm_command() + ["bench", str(SCENARIOS / "paper.toml")] + flags,
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "Traceback" not in result.stderr
