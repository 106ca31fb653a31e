"""The swarm command from outside: every verb as a subprocess, its flags, outputs, exit codes and one-line errors."""

import contextlib
import io
import json
import subprocess

import pytest

from tests.support.procs import ROOT, SCENARIOS, swarm_command


def run(*args, timeout=120):
    return subprocess.run(swarm_command() + list(args), capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def verbs() -> list[list[str]]:
    """Every verb of the CLI, sub-verbs included, read from the parser itself."""
    import argparse

    from swarm.cli import build_parser

    def walk(parser, prefix):
        found = []
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for name, child in action.choices.items():
                    found.append([*prefix, name])
                    found += walk(child, [*prefix, name])
        return found

    return walk(build_parser(), [])


def test_every_verb_has_help_that_names_each_of_its_options():
    import argparse

    from swarm.cli import build_parser

    names = verbs()
    assert {"bench", "validate", "run", "record", "world", "agent", "floor", "perf"} <= {v[0] for v in names}
    assert {("perf", "planner"), ("perf", "tick"), ("perf", "record"), ("perf", "swap")} <= {
        tuple(v) for v in names if len(v) == 2
    }
    from swarm.cli import main

    assert run("--help").stdout.startswith("usage: swarm")  # the console path once; each verb in this process
    for verb in names:
        shown = io.StringIO()
        with contextlib.redirect_stdout(shown), pytest.raises(SystemExit) as exited:
            main([*verb, "--help"])
        assert exited.value.code == 0 and shown.getvalue().startswith(f"usage: swarm {' '.join(verb)}"), verb
        result = argparse.Namespace(stdout=shown.getvalue())
        parser = build_parser()
        for part in verb:  # the verb's own parser, to list its options
            sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
            parser = sub.choices[part]
        for action in parser._actions:
            for flag in action.option_strings:
                assert flag in result.stdout, (verb, flag)


def test_bench_writes_the_report(tmp_path):
    report = tmp_path / "out" / "bench.json"
    result = run(
        "bench",
        str(SCENARIOS / "paper.toml"),
        "--runs",
        "2",
        "--jobs",
        "2",
        "--moving-step",
        "0.4",
        "--report",
        str(report),
    )
    assert result.returncode == 0, result.stderr
    assert "caught" in result.stdout
    data = json.loads(report.read_text())
    assert data["runs"] == 2 and data["caught"] == 2 and data["collisions"] == 0
    assert data["moving_step"] == [0.4]
    assert len(data["per_run"]) == 2


def test_perf_planner_json():
    result = run("perf", "planner", "--obstacles", "10", "--repeat", "20", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["obstacles"] == 10 and data["plan_ms"]["p50"] > 0 and data["plan_ms"]["p99"] >= data["plan_ms"]["p50"]


def test_perf_swap_counts_every_robot_step_of_a_finished_swap():
    result = run("perf", "swap", "--robots", "6", "--repeat", "2", "--planner", "soma,greedy", "--json", timeout=300)
    assert result.returncode == 0, result.stderr
    soma, greedy = (json.loads(line) for line in result.stdout.splitlines())
    assert soma["planner"] == "soma" and greedy["planner"] == "greedy"
    assert soma["outcome"] == "caught" and soma["collisions_obstacle"] + soma["collisions_robot"] == 0
    # every robot plans every tick until it arrives: at least the robots' straight crossings, at most all ticks
    assert 6 * 16 / 0.3 - 6 <= soma["robot_steps"] <= 6 * soma["ticks"]
    assert len(soma["robot_steps_per_s_runs"]) == 2 and soma["robot_steps_per_s"] > 0
    # greedy drives straight through the centre: the swap's meeting point is real
    assert greedy["collisions_robot"] > 0


def test_perf_record_json():
    import statistics

    result = run("perf", "record", "--robots", "2", "--ticks", "20", "--repeat", "2", "--json", timeout=300)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    plain, recorded = data["wall_s_each"]["plain"], data["wall_s_each"]["recorded"]
    assert data["repeat"] == 2 and len(plain) == len(recorded) == 2
    assert data["wall_s_plain"] == pytest.approx(statistics.median(plain), abs=1e-3)  # the listed values are rounded
    assert data["wall_s_recorded"] == pytest.approx(statistics.median(recorded), abs=1e-3)
    pairs = statistics.median(r / p - 1 for p, r in zip(plain, recorded))
    assert data["wall_overhead_paired"] == pytest.approx(pairs, abs=1e-2)  # the median of the pairs' own ratios
    assert data["rrd_mb"] > 0 and data["cpu_s_plain"] > 0 and data["cpu_s_recorded"] > 0


def test_unwritable_report_is_one_line(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = run(
        "bench",
        str(SCENARIOS / "paper.toml"),
        "--runs",
        "1",
        "--max-ticks",
        "5",
        "--report",
        str(blocker / "r.json"),
        "--quiet",
    )
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1 and "cannot write report" in result.stderr


def test_a_recording_that_cannot_be_written_is_one_line_before_anything_runs(tmp_path):
    for verb in (
        ["run", str(SCENARIOS / "paper.toml")],
        ["bench", str(SCENARIOS / "paper.toml"), "--runs", "1"],
        ["record", "--connect", "tcp/127.0.0.1:9", "--run-id", "x", "--out"],
    ):
        result = run(*verb, *([] if verb[0] == "record" else ["--record"]), str(tmp_path))  # a directory
        assert result.returncode == 2, (verb, result.stderr)
        assert result.stderr.strip().splitlines() == [
            f"swarm {verb[0]}: error: cannot write recording {tmp_path}: it is a directory"
        ]


def test_recording_flags_without_a_recording_are_refused():
    for flags, name in ((["--viewer"], "--viewer"), (["--map-every", "5"], "--map-every")):
        result = run("run", str(SCENARIOS / "paper.toml"), *flags)
        assert (
            result.returncode == 2
            and result.stderr.strip() == f"swarm run: error: {name} applies to a recording: add --record PATH"
        )
    result = run("agent", "--robot", "r0", "--map-every", "5")
    assert (
        result.returncode == 2
        and result.stderr.strip() == "swarm agent: error: --map-every applies to the planning data: add --debug"
    )


def test_an_agent_waits_for_a_credentials_file_up_to_its_join_timeout(tmp_path):
    """`swarm run ... &` then `swarm agent --credentials keys/robot-c.json` (README): the file may come a moment
    after the agent starts. One that never comes: the same one-line error, after the join timeout."""
    import time

    from tests.support.procs import free_port

    missing = tmp_path / "keys" / "robot-c.json"
    started = time.monotonic()
    result = run("agent", "--robot", "c", "--credentials", str(missing), "--join-timeout", "1", timeout=30)
    waited = time.monotonic() - started
    assert result.returncode == 2
    assert result.stderr.strip() == f"swarm agent: error: {missing}: no such credentials file"
    assert waited >= 1.0

    from swarm import defaults
    from swarm.process.credentials import ensure_credentials

    agent = subprocess.Popen(
        swarm_command()
        + ["agent", "--robot", "c", "--credentials", str(missing), "--join-timeout", "2"]
        + ["--connect", f"tcp/127.0.0.1:{free_port()}"],  # no world there: it gets past its login, then cannot reach it
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        time.sleep(0.5)
        assert agent.poll() is None  # still waiting for the file
        ensure_credentials(missing.parent, defaults.RUN_ID, ["robot-c"])
        _, stderr = agent.communicate(timeout=30)
    finally:
        if agent.poll() is None:
            agent.kill()
            agent.wait(timeout=5)
    assert agent.returncode == 3, stderr  # unreachable: the credentials were read
    assert "no such credentials file" not in stderr and "robot-c's credentials" in stderr


def test_the_template_verb_runs_but_is_not_listed():
    listed = run("--help")
    assert listed.returncode == 0 and "template" not in listed.stdout and "SUPPRESS" not in listed.stdout
    unknown = run("nope")
    assert unknown.returncode == 2 and "'run'" in unknown.stderr and "template" not in unknown.stderr
    invoked = run("template", "--help")
    assert invoked.returncode == 0 and invoked.stdout.startswith("usage: swarm template")


def test_the_run_options_give_the_world_the_flags_they_were_parsed_from():
    """swarm run's shared flags, parsed once (RunOptions.from_args) and handed to its world (to_argv), mean to the
    world what they meant to the run."""
    from swarm.cli import build_parser
    from swarm.process.options import RunOptions, ScenarioOverrides, Timing

    flags = ["--seed", "7", "--robots", "4", "--planner", "orca", "--moving-step", "0.35", "--max-ticks", "90"]
    flags += ["--mode", "realtime", "--tick-period", "0.2", "--step-timeout", "3", "--rejoin-timeout", "4"]
    for given in ([], flags, [*flags, "--trajectories"]):
        options = RunOptions.from_args(build_parser().parse_args(["run", "s.toml", *given]))
        world = build_parser().parse_args(["world", "s.toml", "--insecure", *options.to_argv()])
        assert ScenarioOverrides.from_args(world) == options.overrides
        assert Timing.from_args(world) == options.timing
        assert world.trajectories == options.trajectories
    assert options.overrides == ScenarioOverrides("orca", 7, 0.35, 4, 90)


def test_the_console_script_and_python_m_end_a_verb_the_same_way(tmp_path):
    import sys
    from pathlib import Path

    script = Path(sys.executable).parent / "swarm"
    if not script.exists():
        pytest.skip("the swarm console script is not installed beside this interpreter")
    args = ["record", "--connect", "tcp/127.0.0.1:9", "--run-id", "x", "--out", str(tmp_path)]  # a directory
    ours = run(*args)
    theirs = subprocess.run([str(script), *args], capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert (ours.returncode, ours.stdout, ours.stderr) == (theirs.returncode, theirs.stdout, theirs.stderr)
    assert ours.returncode == 2


@pytest.mark.parametrize("lidar", [False, True])
def test_perf_env_json(lidar):
    pytest.importorskip("pettingzoo")
    result = run("perf", "env", "--robots", "4", "--steps", "30", "--repeat", "2", "--json", *(["--lidar"] * lidar))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["robots"] == 4 and data["steps"] == 30 and len(data["agent_steps_per_s_runs"]) == 2
    assert data["agent_steps_per_s"] > 0 and data["sensor"] == ("lidar (360 beams)" if lidar else "disc")
