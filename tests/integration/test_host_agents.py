"""``swarm agents`` on loopback: one host's share of a run, each agent's log and exit status, Ctrl-C stopping all."""

import json
import signal
import time

from swarm.protocol.access import WORLD
from tests.support.procs import ROOT, alive, children_of, credentials_of, endpoint, spawn, stop, wait_for_text

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")


def test_a_hosts_share_drives_its_robots_to_the_end_with_a_log_and_a_status_each(tmp_path):
    where, report = endpoint(), tmp_path / "world.json"
    world = spawn(["world", THREE, "--listen", where, "--run-id", "share", "--report", str(report)])
    keys = str(credentials_of("share", WORLD, ["a", "b", "c"]).parent)
    log = tmp_path / "agents.log"
    share = spawn(
        ["agents", "--connect", where, "--run-id", "share", "--robots", "a,b,c", "--credentials", keys]
        + ["--logs", str(tmp_path / "logs")],
        log=log,
    )
    try:
        assert share.wait(timeout=120) == 0, log.read_text()[-2000:]
        assert world.wait(timeout=30) == 0
    finally:
        stop(world, share)
    text = log.read_text()
    pids = {r["id"]: r["pid"] for r in json.loads(report.read_text())["robots"]}
    for robot in "abc":
        own = (tmp_path / "logs" / f"agent-{robot}.log").read_text()
        assert f"[agent {robot}] joined run share" in own and f"[agent {robot}] run ended: caught" in own
        assert f"(pid {pids[robot]})" in own  # the report's pid is the agent's whose log it is
        assert f"[agents] {robot}: exit 0, the run ended" in text
    assert "[agents] 3 of 3 agent(s) saw the run end" in text


def test_ctrl_c_stops_every_agent_and_says_so(tmp_path):
    log = tmp_path / "agents.log"
    share = spawn(  # no world: the agents wait for one
        ["agents", "--connect", endpoint(), "--run-id", "none", "--robots", "r0-r3", "--insecure"], log=log
    )
    try:
        assert wait_for_text(log, "4 agent(s) for run none", timeout=60), log.read_text()
        agents = children_of(share.pid)
        assert len(agents) == 4
        share.send_signal(signal.SIGINT)
        assert share.wait(timeout=30) == 130
        deadline = time.monotonic() + 10
        while any(alive(pid) for pid in agents) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(alive(pid) for pid in agents)
    finally:
        stop(share)
    text = log.read_text()
    assert "[agents] stopping 4 agent(s)" in text and text.count("exit 130, stopped") == 4, text
