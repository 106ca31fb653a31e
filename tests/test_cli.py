import json
import subprocess

from tests.conftest import ROOT, SCENARIOS, swarm_command


def run(*args, timeout=120):
    return subprocess.run(swarm_command() + list(args), capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def test_every_verb_has_help():
    for verb in (["bench"], ["validate"], ["perf"], ["perf", "planner"]):
        result = run(*verb, "--help")
        assert result.returncode == 0 and "usage:" in result.stdout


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


def test_perf_record_json():
    result = run("perf", "record", "--robots", "2", "--ticks", "20", "--repeat", "1", "--json", timeout=300)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["repeat"] == 1 and len(data["wall_s_each"]["plain"]) == len(data["wall_s_each"]["recorded"]) == 1
    assert data["wall_s_recorded"] > 0 and data["rrd_mb"] > 0 and data["cpu_s_plain"] > 0 and data["cpu_s_recorded"] > 0
    assert abs(data["wall_overhead_paired"] - data["wall_overhead"]) < 1e-9  # one pair: both are that pair's ratio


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
