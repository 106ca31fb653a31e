"""The rules of a run — joining, commands, deadlines, pausing, the report — on the in-memory transport: the same
world loop and agent rules as the processes, without sockets or processes, on a virtual clock."""

import json
import re

import numpy as np
import pytest

from swarm.core.kinds import RobotStatus
from swarm.core.scenario import load_scenario
from swarm.protocol import Cmd, Join, JoinOk, Keys, Mode, State, Status, decode, encode, unpack_debug_frames
from swarm.protocol.convert import command
from swarm.protocol.messages import Error
from swarm.session.agent import AgentCore, AgentSettings
from swarm.session.world_host import WorldSettings
from tests.support.golden_trajectories import GOLDEN, digest, load
from tests.support.memory_run import MemoryRun
from tests.support.procs import ROOT

THREE = load_scenario(ROOT / "tests" / "scenarios" / "three.toml")
PAPER = load_scenario(ROOT / "scenarios" / "paper.toml")
GOLDEN_CASES = load()


def settings(**changes) -> WorldSettings:
    return WorldSettings(**{"run_id": "mem", "trajectories": True, **changes})


@pytest.mark.parametrize("name", ["paper", "three", "pursuit", "crowd", "circle-swap-8"])
def test_a_lockstep_run_in_memory_is_the_in_process_run(name):
    path = ROOT / ("tests/scenarios" if name == "three" else "scenarios") / f"{name}.toml"
    scenario = load_scenario(path)
    run = MemoryRun(scenario, settings())
    run.agents(*(r.id for r in scenario.robots))
    outcome = run.run()
    report = run.host.report()
    golden = GOLDEN_CASES[f"{name}/soma/seed=default"]
    paths = {rid: np.array(p) for rid, p in report["trajectories"].items()}
    assert {"ticks": report["ticks"], "outcome": outcome, "sha256": digest(paths)} == golden
    assert report["timing"]["tick_ms"] is not None and all(r["missed_ticks"] == 0 for r in report["robots"])


def test_joins_are_refused_with_reasons_and_the_first_agent_keeps_its_robot():
    run = MemoryRun(THREE, settings())
    agents = run.agents("a", "b", "c")
    replies = []
    ask = lambda key, payload: run.network.query(f"swarm/mem/{key}", payload, replies.append)  # noqa: E731
    run.run_until(lambda: all(a.token for a in agents.values()))
    ask("join/a", encode(Join(robot="a")))  # driven by a live agent
    ask("join/zz", encode(Join(robot="zz")))  # no such robot
    ask("join/b", encode(Join(robot="c")))  # the key and the payload disagree
    ask("join/*", encode(Join(robot="a")))  # a wildcard key
    ask("join/a", b"garbage")
    run.run_until(lambda: len(replies) >= 5)
    reasons = [decode(r, Error).reason for r in replies]
    assert "already driven by an agent" in reasons[0]
    assert "no robot 'zz' in this run" in reasons[1]
    assert "field 'robot' is 'c' but the key names 'b'" in reasons[2]
    assert "a join must be asked on swarm/mem/join/<robot id>" in reasons[3]
    assert "payload is not JSON" in reasons[4]
    assert run.run() == "caught"
    assert [r["pid"] for r in run.host.report()["robots"]] == [100, 101, 102]


def test_commands_that_break_a_rule_are_answered_and_change_nothing():
    run = MemoryRun(THREE, settings(step_timeout=0.5))
    run.agents("a", "b")
    token = run.join_by_hand("c")
    run.run_until(lambda: run.host.phase == "running" and run.host.world.tick >= 2)
    tick = run.host.world.tick
    here = run.host.world.robot_positions[2].copy()
    put = lambda key, payload: run.network.put(f"swarm/mem/{key}", payload)  # noqa: E731
    bad = {
        "stale": encode(command(tick - 1, here, token)),
        "future": encode(command(tick + 1, here, token)),
        "not robot c's join token": encode(command(tick, here, "forged")),
        "not UTF-8": b"\xff",
        "'cmd' expected": encode(Join(robot="c")),
        "no robot '_' in this run": None,
    }
    for payload in bad.values():
        if payload is not None:
            put("cmd/c", payload)
    put("cmd/*", encode(command(tick, here, token)))  # a wildcard key names no robot
    run.network.put("swarm/*/cmd/c", encode(command(tick, here, token)))  # nor does a wildcard run id
    run.run_until(lambda: run.host.world.tick > tick)
    errors = [e.reason for e in run.errors() if e.severity == "error"]
    for reason in bad:
        assert any(reason in e for e in errors), (reason, errors)
    assert sum("no robot '_'" in e for e in errors) == 2
    assert np.array_equal(run.host.world.robot_positions[2], here)  # c held: nothing moved it
    assert run.host.world.stats["c"].missed_ticks >= 1


def documented_reasons() -> list[re.Pattern]:
    """The reasons of docs/protocol.md's table as patterns: its placeholders (N, K, X, …) match anything."""
    doc = (ROOT / "docs" / "protocol.md").read_text()
    table = doc[doc.index("## What is rejected") : doc.index("## Messages")]
    patterns = []
    for row in table.splitlines():
        if not row.startswith("| `"):
            continue
        for cell in re.findall(r"`([^`|]+)`", row.split(" | ")[0]):
            text = re.escape(cell.strip())
            for placeholder in ("'X'", "N", "K", "X", "Y", "D", "S", "…", "<field>", "<run>"):
                text = re.sub(rf"(?<![A-Za-z]){re.escape(re.escape(placeholder))}(?![A-Za-z])", ".*", text)
            patterns.append(re.compile(text))
    return patterns


def test_every_reason_the_world_gives_is_in_the_docs_table():
    patterns = documented_reasons()
    run = MemoryRun(THREE, settings(step_timeout=0.5))
    run.agents("a", "b")
    hostile = [
        b"{",
        b"\xff",
        b"[]",
        encode(command(0, (0, 0), "t")),
        encode(Join(robot="a")),
        b"x" * 70000,
        b'{"v":1,"type":"cmd","tick":-1,"waypoint":[0,0],"token":"t"}',
        b'{"v":3,"type":"cmd","tick":1,"waypoint":[0,0],"token":"t"}',
    ]
    for payload in hostile:  # before the start
        run.network.put("swarm/mem/cmd/a", payload)
    run.network.put("swarm/mem/cmd/zz", encode(command(0, (0, 0), "t")))
    run.run_until(lambda: run.host.world.tick >= 1)
    for payload in hostile:  # while running
        run.network.put("swarm/mem/cmd/a", payload)
    run.run_until(lambda: run.host.world.tick >= 3)
    replies = []
    for key in ("join/a", "join/zz", "join/*"):
        run.network.query(f"swarm/mem/{key}", encode(Join(robot="a")), replies.append)
    run.run_until(lambda: len(replies) == 3)
    reasons = {e.reason for e in run.errors()} | {decode(r, Error).reason for r in replies}
    assert len(reasons) >= 10
    for reason in reasons:
        assert any(p.match(reason) for p in patterns), f"not in docs/protocol.md's table: {reason}"


def test_a_pending_join_holds_the_robot_for_its_grace_then_a_new_join_takes_it():
    run = MemoryRun(THREE, settings())
    replies = []
    ask = lambda: run.network.query("swarm/mem/join/a", encode(Join(robot="a")), replies.append)  # noqa: E731
    ask()  # granted; this agent never declares its liveliness token
    run.run_until(lambda: len(replies) == 1)
    assert decode(replies[0], JoinOk).token
    ask()  # an impostor, or a second agent, right after
    run.run_until(lambda: len(replies) == 2)
    assert "has a pending join" in decode(replies[1], Error).reason
    run.inbox.max_wait = 0.5
    run.run_until(lambda: run.inbox.clock() >= 5.5)
    ask()  # after the grace, the first grant is void
    run.run_until(lambda: len(replies) == 3)
    assert decode(replies[2], JoinOk).token != decode(replies[0], JoinOk).token


def test_a_join_repeated_with_its_nonce_while_pending_gets_the_same_grant_and_no_other_does():
    # seen at 200 robots: the world answered a burst of joins after the agents' 1 s gets had given up, and each
    # agent's retry was refused as a pending join, so the robot lost its agent
    run = MemoryRun(THREE, settings())
    replies = []
    ask = lambda **join: run.network.query("swarm/mem/join/a", encode(Join(robot="a", **join)), replies.append)  # noqa: E731
    ask(pid=7, nonce="n1")
    run.run_until(lambda: len(replies) == 1)
    granted = decode(replies[0], JoinOk)
    for count, other in enumerate(({"pid": 7}, {"pid": 7, "nonce": "n2"}, {}), start=2):  # none, another's, bare
        ask(**other)
        run.run_until(lambda count=count: len(replies) == count)
        assert "has a pending join" in decode(replies[-1], Error).reason
    ask(pid=7, nonce="n1")
    run.run_until(lambda: len(replies) == 5)
    again = decode(replies[-1], JoinOk)
    assert again.token == granted.token and again.robot == granted.robot
    assert run.host.drivers["a"].joins == 1
    run.inbox.max_wait = 0.5
    run.run_until(lambda: run.inbox.clock() >= 5.5)
    ask(pid=8, nonce="n3")  # after the grace the first grant is void, its nonce with it
    run.run_until(lambda: len(replies) == 6)
    assert decode(replies[-1], JoinOk).token != granted.token
    ask(pid=7, nonce="n1")
    run.run_until(lambda: len(replies) == 7)
    assert "has a pending join" in decode(replies[-1], Error).reason


def test_a_join_with_the_nonce_of_the_grant_a_live_agent_holds_gets_it_back_and_another_is_refused():
    # an agent that lost sight of the world for a while (its link cut shorter than the world's lease) joins again:
    # the world never lost it, so it keeps its robot and its token
    run = MemoryRun(THREE, settings())
    agents = run.agents("a", "b", "c")
    run.run_until(lambda: all(a.token for a in agents.values()))
    held = run.host.drivers["a"]
    replies = []
    ask = lambda nonce: run.network.query("swarm/mem/join/a", encode(Join(robot="a", nonce=nonce)), replies.append)  # noqa: E731
    ask(held.nonce)
    ask("someone-else")
    run.run_until(lambda: len(replies) == 2)
    assert decode(replies[0], JoinOk).token == held.token and held.joins == 1
    assert "already driven by an agent" in decode(replies[1], Error).reason


def test_a_robot_granted_before_the_join_deadline_but_marked_absent_joins_when_its_token_comes():
    # found in review: the grant was pending when the deadline marked the robot absent; the agent's nonce retry got
    # the grant back, declared its token, and the robot stayed absent (no sense) until the run ended
    run = MemoryRun(THREE, settings(join_timeout=3.0, step_timeout=0.5))
    replies = []
    ask = lambda: run.network.query("swarm/mem/join/a", encode(Join(robot="a", nonce="n1")), replies.append)  # noqa: E731
    ask()
    run.run_until(lambda: len(replies) == 1)
    granted = decode(replies[0], JoinOk).token
    for agent in run.agents("b", "c").values():
        agent.silent = True
    run.inbox.max_wait = 0.25
    run.run_until(lambda: run.inbox.clock() >= 3.5)
    assert run.host.world.stats["a"].status == "absent"
    ask()
    run.run_until(lambda: len(replies) == 2)
    assert decode(replies[1], JoinOk).token == granted
    run.network.transport().declare_token(run.keys.alive("a"))
    run.run_until(lambda: run.inbox.clock() >= 6.0)
    assert run.host.world.stats["a"].status == "active" and run.host.world.active[run.host.world.index_of("a")]
    assert run.puts_on("sense/a") and any(line.startswith("a rejoined") for line in run.logs)


def test_a_repeated_join_of_a_robot_caught_meanwhile_is_refused_as_finished():
    run = MemoryRun(THREE, settings())
    replies = []
    ask = lambda: run.network.query("swarm/mem/join/a", encode(Join(robot="a", nonce="n1")), replies.append)  # noqa: E731
    ask()
    run.run_until(lambda: len(replies) == 1)
    run.host.world.stats["a"].status = RobotStatus.CAUGHT  # caught while its grant was pending
    ask()
    run.run_until(lambda: len(replies) == 2)
    assert "has finished" in decode(replies[1], Error).reason


def test_an_agent_sends_the_same_join_every_attempt_with_a_nonce_of_its_own():
    first, second = (AgentCore(AgentSettings(run_id="mem", robot="a")) for _ in range(2))
    assert first.join_request() == first.join_request()
    nonces = {decode(core.join_request(), Join).nonce for core in (first, second)}
    assert len(nonces) == 2 and all(len(n) == 16 for n in nonces)


def test_a_flood_of_bad_commands_is_answered_in_bounded_numbers_and_the_run_goes_on():
    run = MemoryRun(THREE, settings(step_timeout=0.5))
    run.agents("a", "b")
    token = run.join_by_hand("c")
    run.run_until(lambda: run.host.world.tick >= 1)
    for k in range(10_000):  # all within one virtual instant
        run.network.put("swarm/mem/cmd/c", b"garbage %d" % k)
        run.network.put(f"swarm/mem/cmd/zz{k}", b"{}")  # keys of robots the run does not have share one budget
    run.run_until(lambda: run.host.world.tick >= 4)
    answers = [e for e in run.errors() if e.severity == "error"]
    per_robot = {robot: sum(1 for e in answers if e.robot == robot) for robot in ("c", "_")}
    assert per_robot["c"] <= 20 + 1 and per_robot["_"] <= 20 + 1  # the cap, and one summary each
    summaries = [e.reason for e in answers if e.reason.startswith("in the last second")]
    assert any("dropped unread" in r for r in summaries) and any("without an answer" in r for r in summaries)
    report = run.host.report()
    assert report["inputs_dropped_unread"] >= 20_000 - 2 * 2000 and report["rejected_unanswered"] > 0
    assert run.host.counters.errors_sent >= 2 * 2000 - 40  # every input read was still judged
    assert (token and run.run() == "incomplete") or run.host.outcome is not None


def test_lockstep_waits_for_a_silent_agent_until_the_step_timeout_then_it_holds():
    run = MemoryRun(THREE, settings(step_timeout=0.5, trajectories=False))
    agents = run.agents("a", "b", "c")
    agents["b"].silent = True
    run.run_until(lambda: run.host.phase == "running")
    started, tick = run.inbox.clock(), run.host.world.tick
    run.run_until(lambda: run.host.world.tick >= tick + 3)
    assert run.inbox.clock() - started == pytest.approx(3 * 0.5, abs=0.01)  # virtual seconds: the deadline, exactly
    assert run.host.world.stats["b"].missed_ticks == 3 and run.host.world.stats["a"].missed_ticks == 0


def test_realtime_applies_a_late_command_at_the_next_tick():
    run = MemoryRun(PAPER, settings(mode=Mode.REALTIME, tick_period=0.1, trajectories=False))
    run.inbox.max_wait = 0.01  # virtual time in small steps: the command below arrives during tick 3
    token = run.join_by_hand("r0")
    run.run_until(lambda: run.host.world.tick == 3)
    start = run.host.world.robot_positions[0].copy()
    late = command(2, start + [0.2, 0.0], token)  # planned for tick 2, arriving during tick 3
    run.network.put("swarm/mem/cmd/r0", encode(late))
    run.run_until(lambda: run.host.world.tick == 4)
    assert np.allclose(run.host.world.robot_positions[0], start + [0.2, 0.0])
    assert not [e for e in run.errors() if e.severity == "error"]


def test_the_last_robot_lost_pauses_the_run_and_its_rejoined_agent_finishes_it():
    run = MemoryRun(PAPER, settings(rejoin_timeout=5.0))
    run.inbox.max_wait = 0.5  # let virtual time pass in steps the test can watch
    first = run.agents("r0")["r0"]
    run.run_until(lambda: run.host.world.tick == 50)
    first.leave()
    run.run_until(lambda: run.host.world.stats["r0"].status == "lost")
    paused_at, now = run.host.world.tick, run.inbox.clock()
    run.run_until(lambda: run.inbox.clock() >= now + 3.0)  # 3 virtual seconds: no tick passes
    assert run.host.world.tick == paused_at and run.host.phase == "running"
    run.agents("r0")
    assert run.run() == "caught"
    report = run.host.report()
    assert report["robots"][0]["joins"] == 2 and report["robots"][0]["caught"]
    assert report["robots"][0]["lost_ticks"] == [paused_at] and report["robots"][0]["rejoin_ticks"] == [paused_at]
    assert any("waiting up to 5 s for an agent to rejoin" in line for line in run.logs)


@pytest.mark.parametrize("others_caught, outcome", [(False, "no_agents"), (True, "incomplete")])
def test_a_robot_lost_for_good_ends_the_run_after_the_rejoin_timeout(others_caught, outcome):
    scenario = THREE if others_caught else PAPER
    run = MemoryRun(scenario, settings(rejoin_timeout=2.0))
    agents = run.agents(*(r.id for r in scenario.robots))
    victim = scenario.robots[-1].id
    run.run_until(lambda: run.host.world.tick == 5)
    agents[victim].leave()
    run.run_until(lambda: run.host.world.stats[victim].status == "lost")
    lost_at = run.inbox.clock()
    assert run.run() == outcome
    assert run.inbox.clock() - lost_at >= 2.0
    status = decode(run.puts_on("status")[-1].payload, Status)
    assert status.phase == "ended" and status.outcome == outcome


def test_a_run_nobody_joins_ends_with_no_agents_and_every_robot_absent():
    run = MemoryRun(THREE, settings(join_timeout=1.0))
    assert run.run() == "no_agents"
    report = run.host.report()
    assert report["outcome"] == "no_agents" and report["ticks"] == 0
    assert {r["status"] for r in report["robots"]} == {"absent"}


def test_debug_attachments_ride_only_on_accepted_commands():
    run = MemoryRun(THREE, settings(step_timeout=0.5))
    run.agents("a", "b", debug=True)
    token = run.join_by_hand("c")
    run.run_until(lambda: run.host.world.tick == 2)
    here = run.host.world.robot_positions[2]
    run.network.put("swarm/mem/cmd/c", encode(command(2, here, "forged")), b"forged")
    run.network.put("swarm/mem/cmd/c", encode(command(2, here, token)), b"ours")
    run.run_until(lambda: run.host.world.tick == 3)
    state = run.puts_on("state")[-1]
    frames = dict(unpack_debug_frames(state.attachment))
    assert decode(state.payload, State).tick == 3
    assert frames["c"] == b"ours" and set(frames) == {"a", "b", "c"}
    assert json.loads(frames["a"])["type"] == "debug"


def test_commands_decode_as_the_world_reads_them():
    cmd = decode(encode(command(7, (1.0, 2.0), "t", plan_ms=0.5)), Cmd)
    assert cmd.tick == 7 and cmd.plan_ms == 0.5 and Keys("mem").robot_of("swarm/mem/cmd/a", "cmd") == "a"
    assert GOLDEN.name == "trajectories.json"


def test_a_world_does_not_start_where_one_for_its_run_id_is_alive():
    from swarm.session.world_loop import WorldConflict, WorldLoop

    run = MemoryRun(PAPER, settings())  # its loop holds the run's world token
    with pytest.raises(WorldConflict, match="a world for run 'mem' is already alive"):
        WorldLoop(run.host, run.network.transport(), run.network.inbox(), run.logs.append)


def test_the_progress_line_counts_collisions_with_obstacles_and_between_robots(monkeypatch):
    """Robot-robot contacts appear in the progress lines, not only obstacle contacts: greedy robots on a circle
    swap collide in the centre."""
    from swarm import defaults

    monkeypatch.setattr(defaults, "PROGRESS_EVERY", 0.0)  # a line every tick
    scenario = load_scenario(ROOT / "scenarios" / "circle-swap-8.toml").with_planner("greedy")
    run = MemoryRun(scenario, settings())
    run.agents(*(r.id for r in scenario.robots))
    run.run()
    lines = [line for line in run.logs if "robot(s) caught" in line]
    assert lines and all(re.search(r"collisions: \d+ with obstacles, \d+ between robots$", line) for line in lines)
    assert int(re.search(r"(\d+) between robots$", lines[-1]).group(1)) > 0, lines[-1]


def test_realtime_refuses_a_late_command_once_another_late_one_has_moved_the_robot():
    # over a link with 100 ms of lag at 10 ticks/s every command came a tick late, and each was applied from where
    # the previous late one had taken the robot, a path nobody planned: robot a touched the obstacle of three.toml
    run = MemoryRun(PAPER, settings(mode=Mode.REALTIME, tick_period=0.1, trajectories=False))
    run.inbox.max_wait = 0.01
    token = run.join_by_hand("r0")
    run.run_until(lambda: run.host.world.tick == 3)
    start = run.host.world.robot_positions[0].copy()
    run.network.put("swarm/mem/cmd/r0", encode(command(2, start + [0.2, 0.0], token)))  # late: it moves the robot
    run.run_until(lambda: run.host.world.tick == 4)
    moved = run.host.world.robot_positions[0].copy()
    assert np.allclose(moved, start + [0.2, 0.0])
    run.network.put("swarm/mem/cmd/r0", encode(command(3, start + [0.4, 0.0], token)))  # late, planned from `start`
    run.run_until(lambda: run.host.world.tick == 5)
    assert np.allclose(run.host.world.robot_positions[0], moved)  # it held
    warnings = [e.reason for e in run.errors() if e.severity == "warning"]
    assert any("(late, and the robot has moved since: it holds)" in w for w in warnings), warnings
    run.network.put("swarm/mem/cmd/r0", encode(command(4, moved + [0.2, 0.0], token)))  # late, but it held at 4
    run.run_until(lambda: run.host.world.tick == 6)
    assert np.allclose(run.host.world.robot_positions[0], moved + [0.2, 0.0])
