"""swarm.testing, the pytest plugin for people testing their own agents, and swarm.run with processes beneath it:
its example test passes, and a failing run says why."""

import subprocess
import sys

import pytest

from swarm import RunError, run
from tests.support.procs import ROOT


def test_the_plugins_example_test_passes_under_pytest():
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(ROOT / "examples" / "test_my_agent.py")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-2000:]
    assert "3 passed" in result.stdout


def test_an_agent_that_never_joins_fails_the_assertion_with_the_outcome_and_the_logs(tmp_path):
    silent = [sys.executable, "-c", "import sys, time; print('my agent starts', file=sys.stderr); time.sleep(60)"]
    result = run(
        ROOT / "scenarios" / "paper.toml", processes=True, agents={"r0": silent}, join_timeout=2.0, workdir=tmp_path
    )
    assert result.outcome == "no_agents" and result.robots["r0"].status == "absent"
    with pytest.raises(AssertionError) as info:
        result.assert_caught()
    message = str(info.value)
    assert "outcome no_agents after 0 ticks" in message and "my agent starts" in message


def test_bad_requests_are_one_line_errors(tmp_path):
    with pytest.raises(RunError, match="no robot zz") as info:
        run(ROOT / "scenarios" / "paper.toml", processes=True, agents={"zz": ["true"]})
    assert "\n" not in str(info.value)
    with pytest.raises(RunError, match="cannot start"):
        run(
            ROOT / "scenarios" / "paper.toml",
            processes=True,
            agents={"r0": ["/no/such/agent"]},
            join_timeout=2.0,
            workdir=tmp_path,
        )


def test_a_run_that_does_not_end_in_time_is_stopped_and_reported(tmp_path):
    silent = [sys.executable, "-c", "import time; time.sleep(60)"]
    with pytest.raises(RunError, match="did not end within 1 s"):
        run(
            ROOT / "scenarios" / "paper.toml",
            processes=True,
            agents={"r0": silent},
            timeout=1.0,
            join_timeout=30.0,
            workdir=tmp_path,
        )


def test_a_failing_run_says_what_the_world_saw_of_each_robot(tmp_path):
    silent = [sys.executable, "-c", "import time; time.sleep(60)"]
    result = run(
        ROOT / "scenarios" / "paper.toml", processes=True, agents={"r0": silent}, join_timeout=2.0, workdir=tmp_path
    )
    assert result.explain() == ["r0: absent; never sent a command"]
    with pytest.raises(AssertionError, match="r0: absent; never sent a command"):
        result.assert_caught()


def test_a_run_that_hangs_says_which_robots_the_world_was_waiting_for(tmp_path):
    three = ROOT / "tests" / "scenarios" / "three.toml"
    with pytest.raises(RunError) as info:
        run(
            three,
            planner="tests.support.slow_planner:Hang",
            step_timeout=60.0,
            timeout=5.0,
            processes=True,
            workdir=tmp_path,
        )
    message = str(info.value)
    assert "did not end within 5 s" in message and "the world was waiting for: a, b, c" in message, message
    assert "a: active; last command at tick 0" in message
