"""swarm.Agent's hooks, before any world is looked for: flags of its own, ``start`` ending it with a code, ``close``
always, and one-line errors (the ROS 2 bridge is one such agent)."""

import pytest

import swarm
from swarm.cli.app import main
from swarm.cli.common import UsageError
from swarm.defaults import Exit


class Probe(swarm.Agent):
    name = "probe"

    def __init__(self, code):
        self.code, self.calls = code, []

    def add_arguments(self, parser):
        parser.add_argument("--gain", type=float, default=1.0)

    def start(self):
        self.calls.append(("start", self.args.gain, self.args.robot))
        self.log("starting")
        if self.code == "usage":
            raise UsageError("--gain: too high")  # as the bridge's own flag checks do
        return self.code

    def plan(self, observation):
        raise AssertionError("no world: never planned")

    def close(self):
        self.calls.append(("close",))


def test_an_agent_has_flags_of_its_own_and_start_can_end_it_with_a_code(capsys):
    probe = Probe(Exit.UNREACHABLE)
    assert probe.main(["--robot", "r3", "--insecure", "--gain", "2.5"]) == Exit.UNREACHABLE
    assert probe.calls == [("start", 2.5, "r3"), ("close",)]
    assert capsys.readouterr().err.strip().endswith("[probe r3] starting")


def test_an_error_in_start_is_one_line_and_close_still_runs(capsys):
    probe = Probe("usage")
    assert probe.main(["--robot", "r0", "--insecure"]) == Exit.USAGE
    assert probe.calls[-1] == ("close",)
    assert capsys.readouterr().err.strip().splitlines()[-1] == "probe: error: --gain: too high"


def test_an_agents_standard_flags_are_checked_as_swarm_agents_are(capsys):
    with pytest.raises(SystemExit) as stopped:
        Probe(None).main(["--insecure"])  # no --robot
    assert stopped.value.code == 2 and "--robot" in capsys.readouterr().err


def test_the_ros2_bridges_own_flags_give_one_line_errors_as_a_verb_of_swarm(capsys):
    pytest.importorskip("rosbags")
    assert main(["ros2", "--robot", "r0", "--insecure", "--wait", "2"]) == Exit.USAGE
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["swarm ros2: error: --wait 2: must be in [0, 1] (a share of the step timeout)"]
