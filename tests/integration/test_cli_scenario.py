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


def test_swarm_scenario_writes_a_circle_swap_that_validates_and_scales(tmp_path):
    out = tmp_path / "swap-40.toml"
    made = subprocess.run(
        swarm_command() + ["scenario", "circle-swap", "--robots", "40", "--planner", "orca", "-o", str(out)],
        capture_output=True, text=True, timeout=60, cwd=ROOT,
    )  # fmt: skip
    assert made.returncode == 0, made.stderr
    checked = subprocess.run(
        swarm_command() + ["validate", str(out)], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert checked.returncode == 0 and "40 robot(s)" in checked.stdout and "40 target(s)" in checked.stdout
    printed = subprocess.run(
        swarm_command() + ["scenario", "circle-swap", "--robots", "40", "--planner", "orca"],
        capture_output=True, text=True, timeout=60, cwd=ROOT,
    )  # fmt: skip
    assert printed.stdout == out.read_text()


@pytest.mark.parametrize(
    ("flags", "says"),
    [
        (["circle-swap", "--robots", "1"], "--robots 1: a circle swap needs at least 2 robots"),
        (["circle-swap", "--robots", "4", "--planner", "nope"], "unknown planner 'nope'"),
        (["circle-swap", "--robots", "4", "--radius", "0"], "--radius: must be a finite number > 0"),
        (["circle-swap"], "--robots"),
        (["square", "--robots", "4"], "invalid choice: 'square'"),
        (["circle-swap", "--robots", "4", "-o", "/nonexistent/dir/x.toml"], "cannot write"),
    ],
)
def test_swarm_scenarios_refusals_are_one_line(flags, says):
    result = subprocess.run(
        swarm_command() + ["scenario", *flags], capture_output=True, text=True, timeout=60, cwd=ROOT
    )
    assert result.returncode == 2 and result.stdout == ""
    assert len(result.stderr.strip().splitlines()) == 1 and says in result.stderr, result.stderr
