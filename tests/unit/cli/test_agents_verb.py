"""``swarm agents``: its one-line refusals, before any agent starts (the runs themselves: test_partitions.py and
tests/integration/test_host_agents.py)."""

import pytest

from swarm.cli.app import main
from swarm.defaults import Exit
from swarm.process.host_agents import exit_meaning


@pytest.mark.parametrize(
    "flags, said",
    [
        (["--robots", "r5-r2", "--insecure"], "--robots r5-r2: 'r5-r2' runs backwards"),
        (["--robots", "r0"], "give --credentials DIR (robot-<id>.json for each robot) or --insecure"),
        (["--robots", "r0", "--insecure", "--credentials", "x"], "give --credentials DIR"),
        (["--robots", "r0", "--credentials", "/nonexistent"], "--credentials /nonexistent: not a directory"),
        (["--robots", "r0-r6", "--credentials", "{tmp}"], "no robot-r0.json, robot-r1.json, robot-r2.json, robot-r3"),
        (["--robots", "r0", "--insecure", "--world-grace", "0"], "--world-grace"),
    ],
)
def test_bad_flags_get_one_line_and_exit_2(flags, said, tmp_path, capsys):
    flags = [f.replace("{tmp}", str(tmp_path)) for f in flags]
    try:
        code = main(["agents", *flags])
    except SystemExit as exc:  # argparse's own refusals
        code = exc.code
    assert code == Exit.USAGE
    err = capsys.readouterr().err.strip()
    assert said in err and len(err.splitlines()) == 1, err
    if "robot-r0.json" in said:
        assert "and 2 more there" in err


def test_a_foreign_credentials_file_is_refused_by_name(tmp_path, capsys):
    from swarm.process.credentials import ensure_credentials, run_users

    ensure_credentials(tmp_path, "another-run", run_users(["r0"]))
    assert main(["agents", "--robots", "r0", "--run-id", "lab", "--credentials", str(tmp_path)]) == Exit.USAGE
    err = capsys.readouterr().err.strip()
    assert "robot-r0" in err and "another-run" in err and len(err.splitlines()) == 1, err


def test_every_exit_code_has_a_meaning():
    assert exit_meaning(0) == "the run ended" and exit_meaning(3).startswith("the world was unreachable")
    assert exit_meaning(-9) == "killed by signal 9" and exit_meaning(None) == "still running"
    assert exit_meaning(77) == "failed"
