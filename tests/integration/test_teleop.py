"""swarm teleop and swarm run --teleop through a pseudo-terminal: the arrow keys move the robot the way they say,
q ends it with exit 0, and the terminal's settings are as they were."""

import json
import re
import subprocess
import termios
from pathlib import Path

import pytest

from tests.support.procs import ROOT, SWARM, endpoint, spawn, stop
from tests.support.pty_run import PtyRun

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
UP, DOWN, RIGHT, LEFT = b"\x1b[A", b"\x1b[B", b"\x1b[C", b"\x1b[D"
# the status line: "r0 · vx +0.40 vy -0.20 m/s · at (1.20, -0.60) · tick 31 · arrows drive ..."
STATUS = re.compile(rb"(\w+) \xc2\xb7 [^\r]*? at \((-?[\d.]+), (-?[\d.]+)\)[^\r]*? tick (\d+) ")


def last_status(out: bytes) -> tuple[float, float, int] | None:
    """Where the status line last said the robot was, and at which tick."""
    found = STATUS.findall(out)
    return None if not found else (float(found[-1][1]), float(found[-1][2]), int(found[-1][3]))


def at_tick(n: int):
    return lambda out: (last_status(out) or (0, 0, -1))[2] >= n


ONE_ROBOT = """
name = "keyboard"
bounds = [-10.0, -10.0, 10.0, 10.0]
max_ticks = 200
dt = 0.1
[[robots]]
id = "r0"
start = [0.0, 0.0]
radius = 0.3
sensor_range = 2.0
moving_step = 0.1
target = "far"
{kinematics}
[[targets]]
id = "far"
start = [9.0, -9.0]
"""


def drive(tmp_path: Path, kinematics: str, keys: bytes) -> list[list[float]]:
    """A world on loopback, the teleop agent on a pty; ``keys`` once it drives, then q. The robot's trajectory."""
    scenario, report = tmp_path / "keyboard.toml", tmp_path / "world.json"
    scenario.write_text(ONE_ROBOT.format(kinematics=kinematics))
    where = endpoint()
    world = spawn(
        ["world", str(scenario), "--listen", where, "--run-id", "keys", "--insecure", "--report", str(report)]
        + ["--trajectories", "--rejoin-timeout", "0.2"],
        log=tmp_path / "world.log",
    )
    # 20 ms a tick: the keys act within a few ticks, and the test takes a second or two
    teleop = PtyRun(["teleop", "--connect", where, "--run-id", "keys", "--robot", "r0", "--insecure", "--pace", "0.02"])
    try:
        assert teleop.read_until(at_tick(1), timeout=30), teleop.text()
        teleop.write(keys)
        assert teleop.read_until(at_tick(last_status(teleop.output)[2] + 60), timeout=30), teleop.text()
        teleop.write(b"q")
        assert teleop.wait(timeout=30) == 0, teleop.text()
        assert termios.tcgetattr(teleop.slave) == teleop.settings_before  # cbreak undone
        assert world.wait(timeout=30) == 0 or json.loads(report.read_text())["outcome"] == "no_agents"
    finally:
        teleop.close()
        stop(world)
    assert "r0 · " in teleop.text()  # the status line
    return json.loads(report.read_text())["trajectories"]["r0"]


def test_holonomic_arrows_move_along_the_world_axes(tmp_path):
    path = drive(tmp_path, "", RIGHT + RIGHT + DOWN)  # vx = 2/5 of 1 m/s, vy = -1/5
    (x0, y0), (x1, y1) = path[0], path[-1]
    assert x1 - x0 > 0.2 and y1 - y0 < -0.1
    assert (x1 - x0) == pytest.approx(-2 * (y1 - y0), rel=0.1)  # the direction the keys say


def test_unicycle_up_drives_along_the_heading_and_left_turns_it(tmp_path):
    unicycle = 'kinematics = { kind = "unicycle", max_speed = 1.0, max_angular_speed = 90 }'
    path = drive(tmp_path, unicycle, UP + UP + LEFT)  # forward, turning counter-clockwise: +x first, then +y
    (x0, y0), (x1, y1) = path[0], path[-1]
    assert x1 - x0 > 0.1 and y1 - y0 > 0.05


def test_swarm_run_teleop_drives_one_robot_the_agents_the_others(tmp_path):
    report = tmp_path / "run.json"
    paced = ["--mode", "realtime", "--tick-period", "0.05"]
    run = PtyRun(["run", THREE, "--teleop", "a", *paced, "--report", str(report), "--trajectories"])
    try:
        assert run.read_until(at_tick(2), timeout=60), run.text()
        run.write(UP + UP)
        assert run.read_until(lambda out: last_status(out)[1] >= 0.4, timeout=30), run.text()
        run.write(b"q")
        assert run.wait(timeout=60) == 0, run.text()
        assert termios.tcgetattr(run.slave) == run.settings_before
    finally:
        run.close()
    data = json.loads(report.read_text())
    assert f"report: {report}" in run.text() and data["outcome"] == "interrupted"
    a = data["trajectories"]["a"]
    assert a[-1][0] == pytest.approx(0.0) and a[-1][1] > 0.3  # straight up, as pressed
    others = {r["id"]: r for r in data["robots"] if r["id"] != "a"}
    assert all(r["path_length"] > 1.0 for r in others.values())  # driven by their agents meanwhile


def test_ctrl_c_during_swarm_run_teleop_restores_the_terminal(tmp_path):
    report = tmp_path / "run.json"
    run = PtyRun(
        ["run", THREE, "--teleop", "a", "--mode", "realtime", "--tick-period", "0.05", "--report", str(report)]
    )
    try:
        assert run.read_until(at_tick(2), timeout=60), run.text()
        run.interrupt()
        assert run.wait(timeout=60) == 130, run.text()
        assert termios.tcgetattr(run.slave) == run.settings_before
    finally:
        run.close()
    assert f"report: {report}" in run.text() and json.loads(report.read_text())["outcome"] == "interrupted"


@pytest.mark.parametrize(
    "args",
    [
        ["teleop", "--robot", "r0", "--insecure"],
        ["run", THREE, "--teleop", "a"],
    ],
)
def test_not_a_terminal_is_one_line_and_exit_2(args):
    done = subprocess.run(SWARM + args, cwd=ROOT, stdin=subprocess.DEVNULL, capture_output=True, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.decode().strip().splitlines()
    assert len(lines) == 1 and "not a terminal" in lines[0] and "Traceback" not in lines[0]
