"""Agents forked from the agent template (swarm.agents.template): ``swarm run`` works through it, nothing outlives a
killed launcher, and an agent that crashes there is reported as one started on its own would be."""

import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import uuid
from pathlib import Path

import pytest

from tests.support.procs import ROOT, alive, children_of, spawn, stop, wait_for_text

PAPER = str(ROOT / "scenarios" / "paper.toml")
THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
SLOW = ["--moving-step", "0.01", "--max-ticks", "100000", "--mode", "realtime", "--tick-period", "0.05"]

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the template needs Linux")


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text().replace("\0", " ")
    except OSError:
        return ""


def marked(mark: str) -> list[int]:
    """Every live process whose environment holds ``SWARM_TEST_MARK=<mark>`` (a launcher's whole tree)."""
    found = []
    for entry in os.listdir("/proc"):
        if entry.isdigit() and entry != str(os.getpid()):
            try:
                environ = Path(f"/proc/{entry}/environ").read_bytes()
            except OSError:
                continue
            if f"SWARM_TEST_MARK={mark}".encode() in environ.split(b"\0") and alive(int(entry)):
                found.append(int(entry))
    return found


@pytest.mark.parametrize("scenario,robots", [(PAPER, 1), (THREE, 3)])
def test_swarm_run_forks_its_agents_from_the_template(tmp_path, scenario, robots):
    report, log = tmp_path / "run.json", tmp_path / "run.log"
    run = spawn(["run", scenario, "--report", str(report), "--moving-step", "0.4"], log=log)
    seen: dict[int, str] = {}
    policies: dict[int, int] = {}  # each child's scheduling policy, as last seen
    try:
        deadline = time.monotonic() + 120
        while run.poll() is None and time.monotonic() < deadline:
            for pid in children_of(run.pid):
                seen.setdefault(pid, cmdline(pid))
                try:
                    policies[pid] = os.sched_getscheduler(pid)
                except OSError:  # gone meanwhile
                    pass
            time.sleep(0.02)
        assert run.wait(timeout=10) == 0, log.read_text()[-3000:]
    finally:
        stop(run)
    data = json.loads(report.read_text())
    pids = [r["pid"] for r in data["robots"]]
    assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"]) and len(set(pids)) == robots
    for pid in pids:  # each agent was the launcher's own child, forked from the template (its command line)
        assert pid in seen and " template --control-fd " in seen[pid], (pid, seen)
    # the agents plan under SCHED_BATCH (agents.robot.schedule_as_batch), the world keeps the normal policy
    assert all(policies.get(pid) == os.SCHED_BATCH for pid in pids), policies
    assert policies.get(data["world_pid"]) == os.SCHED_OTHER, (data["world_pid"], policies)
    text = log.read_text()
    assert "Traceback" not in text and "exited with code" not in text and "on their own" not in text, text
    # counted in the whole text, not per line: agents write to one pipe, and a loaded machine once gave a log where
    # one of three "joined run" lines was not where a line-by-line count looked for it
    assert len(re.findall(r"\[agent \w+\] joined run", text)) == robots, text
    assert len(re.findall(r"\[agent \w+\][^\n]*run ended: caught", text)) == robots, text


def _kill_and_expect_nothing_left(run, mark: str) -> None:
    """SIGKILL the launcher: within 5 s no process of the run (carrying ``mark``) may be left."""
    run.send_signal(signal.SIGKILL)
    run.wait(timeout=10)
    deadline = time.monotonic() + 5
    while marked(mark) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not marked(mark), [cmdline(pid) for pid in marked(mark)]


def test_sigkill_of_the_launcher_leaves_no_process(tmp_path):
    log, mark = tmp_path / "run.log", uuid.uuid4().hex
    run = spawn(["run", THREE, *SLOW], log=log, env={**os.environ, "SWARM_TEST_MARK": mark})
    try:
        assert wait_for_text(log, "running:", timeout=60), log.read_text()
        tree = marked(mark)
        children = children_of(run.pid)
        assert len(children) == 4 and set(children) <= set(tree)  # the world and 3 agents (the template has left)
        _kill_and_expect_nothing_left(run, mark)
    finally:
        stop(run)
        for pid in marked(mark):
            os.kill(pid, signal.SIGKILL)


def test_sigkill_of_the_launcher_while_the_template_forks_leaves_no_process(tmp_path):
    log, mark = tmp_path / "run.log", uuid.uuid4().hex
    run = spawn(["run", THREE, *SLOW, "--robots", "40"], log=log, env={**os.environ, "SWARM_TEST_MARK": mark})
    try:
        assert wait_for_text(log, "joined run", timeout=60), log.read_text()  # agents are being forked
        _kill_and_expect_nothing_left(run, mark)
    finally:
        stop(run)
        for pid in marked(mark):
            os.kill(pid, signal.SIGKILL)


def test_an_agent_killed_in_a_run_is_reported_with_its_exit_code(tmp_path):
    log, report = tmp_path / "run.log", tmp_path / "run.json"
    paced = ["--moving-step", "0.01", "--max-ticks", "300", "--mode", "realtime", "--tick-period", "0.02"]
    run = spawn(["run", THREE, *paced, "--report", str(report)], log=log)
    try:
        assert wait_for_text(log, "running:", timeout=60), log.read_text()
        agents = [pid for pid in children_of(run.pid) if " world " not in cmdline(pid)]
        assert len(agents) == 3
        victim = agents[0]
        os.kill(victim, signal.SIGKILL)
        assert run.wait(timeout=120) == 0  # the run goes on without it (incomplete is a result)
    finally:
        stop(run)
    text = log.read_text()
    data = json.loads(report.read_text())
    lost = [r for r in data["robots"] if r["pid"] == victim]
    assert len(lost) == 1 and lost[0]["status"] == "lost"
    assert f"(pid {victim}) exited with code -9" in text, text[-3000:]


CRASHING_TEMPLATE = textwrap.dedent(
    """
    import sys
    from swarm.agents.template import prepare, serve

    def run(argv):
        sys.stderr.write(f"agent {argv[-1]} starts\\n")  # one write: the agents start at once, on one file
        if argv[-1] == "crash":
            raise ZeroDivisionError("a bug in the agent")
        return int(argv[-1])

    prepare()
    sys.exit(serve(int(sys.argv[sys.argv.index("--control-fd") + 1]), run))
    """
)


def test_an_agent_that_crashes_in_the_template_prints_its_traceback_and_exits_1(tmp_path):
    """As an agent process started on its own: the traceback on its stderr, exit code 1; the others are unaffected
    and every exit code reaches the launcher (here, this test's process)."""
    from swarm.process.children import stop_all
    from swarm.process.template_client import AgentTemplate

    script = tmp_path / "template.py"
    script.write_text(CRASHING_TEMPLATE)
    err = tmp_path / "stderr"
    with open(err, "w") as stderr:
        saved = os.dup(2)
        os.dup2(stderr.fileno(), 2)  # the template and its agents inherit our stderr
        try:
            template = AgentTemplate([sys.executable, str(script)])
        finally:
            os.dup2(saved, 2)
            os.close(saved)
    try:
        agents = template.spawn([["agent", "crash"], ["agent", "0"], ["agent", "7"]])
    finally:
        template.close()
    try:
        codes = [a.wait(timeout=30) for a in agents]
    finally:
        stop_all(agents, grace=1.0)
    assert codes == [1, 0, 7]
    assert template.process.wait(timeout=10) == 0
    text = err.read_text()
    assert "Traceback (most recent call last)" in text and "ZeroDivisionError: a bug in the agent" in text, text
    assert all(f"agent {a} starts" in text for a in ("crash", "0", "7")), text


SLOW_FORKING_TEMPLATE = textwrap.dedent(
    """
    import os, sys, time
    from swarm.agents import template

    log = sys.argv[sys.argv.index("--log") + 1]
    fork = template.os.fork

    def slow_fork():  # each fork of the template takes 0.15 s: agents started at once would start before the last
        pid = fork()
        if pid and os.getpid() == TEMPLATE:
            time.sleep(0.15)
            with open(log, "a") as out:
                out.write(f"forked {time.monotonic()!r}\\n")
        return pid

    def run(argv):
        with open(log, "a") as out:
            out.write(f"agent {argv[-1]} {time.monotonic()!r}\\n")
        return 0

    TEMPLATE = os.getpid()
    template.prepare()
    template.os.fork = slow_fork
    sys.exit(template.serve(int(sys.argv[sys.argv.index("--control-fd") + 1]), run))
    """
)


def test_the_agents_of_a_batch_start_once_the_template_has_forked_them_all(tmp_path):
    """Agents forked while the template is still forking their batch would take its CPU (measured: 100 agents on 2
    cores made its forks 5 x slower, one agent at a time): a batch's agents hold until the last one is forked."""
    from swarm.process.children import stop_all
    from swarm.process.template_client import AgentTemplate

    script, log = tmp_path / "template.py", tmp_path / "log"
    script.write_text(SLOW_FORKING_TEMPLATE)
    template = AgentTemplate([sys.executable, str(script), "--log", str(log)])
    try:
        agents = template.spawn([["agent", str(k)] for k in range(4)])
    finally:
        template.close()
    try:
        assert [a.wait(timeout=30) for a in agents] == [0, 0, 0, 0]
    finally:
        stop_all(agents, grace=1.0)
    lines = [line.split() for line in log.read_text().splitlines()]
    forks = [float(line[1]) for line in lines if line[0] == "forked"]
    starts = {line[1]: float(line[2]) for line in lines if line[0] == "agent"}
    assert len(forks) == 4 and sorted(starts) == ["0", "1", "2", "3"], lines
    assert min(starts.values()) >= max(forks) - 0.15, (forks, starts)  # the last fork's return, minus its sleep


def test_agents_of_a_batch_the_template_never_answered_for_exit_without_running(tmp_path, capfd):
    """The template dies while it forks a batch: the launcher learns no pid of that batch and starts those robots'
    agents on its own, so the agents already forked must not run beside them: each says so and exits, none runs."""
    import threading

    from swarm.process.template_client import AgentTemplate

    script, log = tmp_path / "template.py", tmp_path / "log"
    script.write_text(SLOW_FORKING_TEMPLATE)
    template = AgentTemplate([sys.executable, str(script), "--log", str(log)])

    def kill_after_two_forks():
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and (not log.exists() or log.read_text().count("forked") < 2):
            time.sleep(0.01)
        template.process.kill()

    killer = threading.Thread(target=kill_after_two_forks)
    killer.start()
    try:
        with pytest.raises(OSError, match="template exited"):
            template.spawn([["agent", "--robot", f"r{k}"] for k in range(6)])
    finally:
        killer.join(30)
        template.close()
    codes, deadline = [], time.monotonic() + 15
    while time.monotonic() < deadline:  # the forked agents (and intermediates) are ours now: a child subreaper
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            break  # none left
        if pid:
            codes.append(os.waitstatus_to_exitcode(status))
        else:
            time.sleep(0.01)
    forked = log.read_text().count("forked")
    said = capfd.readouterr().err.count("was not released: it exits")
    # (exit codes: the agents' are 1, but an intermediate whose pipe's reader died exits 1 too, and agents orphaned
    # after the subreaper setting is given back go to init: only what they said and did is checked)
    assert forked >= 2 and said >= forked, (forked, said, codes)
    assert "agent r" not in log.read_text(), log.read_text()  # none ran


def test_a_template_too_slow_to_answer_is_stopped_and_its_unanswered_agents_never_run(tmp_path):
    """The launcher gives up waiting for a batch's answers and starts those robots' agents on its own: the template,
    still forking, must not release its agents later (found by a review: they ran beside the launcher's, untracked)."""
    from swarm.process.template_client import AgentTemplate

    script, log = tmp_path / "template.py", tmp_path / "log"
    script.write_text(SLOW_FORKING_TEMPLATE)
    template = AgentTemplate([sys.executable, str(script), "--log", str(log)])
    try:
        template.spawn([["agent", "--robot", "warm-up"]], timeout=60)  # the template's imports done
        with pytest.raises(OSError, match=r"did not answer within 0\.5 s"):
            template.spawn([["agent", "--robot", f"r{k}"] for k in range(6)], timeout=0.5)  # 6 forks of 0.15 s
        assert template.process.poll() is not None  # stopped
    finally:
        template.close()
    time.sleep(1.0)  # time enough for a released agent to run
    assert [line for line in log.read_text().splitlines() if line.startswith("agent r")] == [], log.read_text()


def test_the_template_refuses_to_start_once_zenoh_is_imported():
    result = subprocess.run(
        [sys.executable, "-c", "import zenoh; from swarm.agents.template import prepare; prepare()"],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=ROOT,
    )
    assert result.returncode != 0 and "zenoh was imported before the agent template forks" in result.stderr


def test_a_fault_while_planning_where_the_sense_arrives_fails_the_agent_as_before():
    """In a lockstep run our agents plan on the transport's thread (swarm.session.agent._Answer): an unreadable
    sense is logged and skipped as before; any other fault reaches the loop, which raises it (traceback, exit 1)."""
    from swarm.protocol import ProtocolError
    from swarm.session.agent import _Answer, _loop
    from swarm.session.memory import MemoryInbox, MemoryNetwork

    class Core:  # an AgentCore whose input is unreadable, then whose planner has a bug
        calls = 0

        def on_sense(self, payload):
            self.calls += 1
            if self.calls == 1:
                raise ProtocolError("payload is not JSON")
            raise ZeroDivisionError("a bug in the planner")

    inbox, puts, logs = MemoryInbox(MemoryNetwork()), [], []
    core = Core()
    answer = _Answer(core, lambda *a: puts.append(a), inbox, logs.append)
    answer(b"x")
    assert logs == ["ignored an unreadable sense message: payload is not JSON"] and inbox.get(0) is None
    answer(b"{}")
    answer(b"{}")  # after a fault nothing more is planned
    assert core.calls == 2 and puts == []
    with pytest.raises(ZeroDivisionError, match="a bug in the planner"):
        _loop(core, inbox, None, 1.0, logs.append, lambda gone_for: None)


def test_stopping_the_answers_waits_for_the_one_being_planned():
    """The loop stops answering before the transport closes; a sense being answered on the transport's thread at
    that moment is put first (Zenoh cannot undeclare a publisher another thread is putting on: "Already
    borrowed"), and nothing is answered after."""
    import threading

    from swarm.session.agent import _Answer
    from swarm.session.memory import MemoryInbox, MemoryNetwork

    planning, release, puts = threading.Event(), threading.Event(), []

    class Core:
        def on_sense(self, payload):
            planning.set()
            release.wait(10)
            return payload, None

    answer = _Answer(Core(), lambda *a: puts.append(a[0]), MemoryInbox(MemoryNetwork()), print)
    thread = threading.Thread(target=answer, args=(b"tick 7",))
    thread.start()
    assert planning.wait(10)
    stopper = threading.Thread(target=answer.stop)
    stopper.start()
    stopper.join(0.2)
    assert stopper.is_alive() and puts == []  # stop waits while the plan runs
    release.set()
    stopper.join(10)
    thread.join(10)
    assert not stopper.is_alive() and puts == [b"tick 7"]
    answer(b"tick 8")
    assert puts == [b"tick 7"]


def test_a_refused_fork_in_a_batch_leaves_no_agent_untracked():
    """The template answers every request of a batch in order; one refusal (or an unreadable line) in the middle
    must not hide the agents forked after it, or the launcher would start a second agent for their robots."""
    import socket as sockets

    from swarm.process.template_client import AgentTemplate

    ours, theirs = sockets.socketpair()
    template = AgentTemplate.__new__(AgentTemplate)  # the exchange alone: no template process
    template._socket, template._buffer = ours, b""
    try:
        theirs.sendall(b'{"pid": 101}\n{"error": "fork: out of memory"}\nnot json\n{"pid": 104}\n')
        forked = template.spawn([["agent", "--robot", r] for r in "abcd"], timeout=5.0)
    finally:
        ours.close()
        theirs.close()
    assert [None if f is None else f.pid for f in forked] == [101, None, None, 104]
    assert [f.args[-1] for f in forked if f is not None] == ["a", "d"]
    assert len(template.refusals) == 2 and "out of memory" in template.refusals[0]
