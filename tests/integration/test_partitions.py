"""Runs across hosts with the network failing between them: the world on host W, agents on hosts B and C (network
namespaces on one bridge, tests/support/netns.py); a host partitioned for 3 s mid-run, then healed."""

from __future__ import annotations

import json
import time

import pytest

from swarm.protocol.access import WORLD
from tests.support.netns import hosts, why_no_namespaces
from tests.support.procs import ROOT, credentials_of, stop, wait_for_text

pytestmark = pytest.mark.skipif(why_no_namespaces() is not None, reason=str(why_no_namespaces()))

THREE = str(ROOT / "tests" / "scenarios" / "three.toml")
PORT = 7447  # every host has its own ports
PARTITION = 3.0  # seconds


def ticks_of(log_text: str, robot: str, what: str) -> list[int]:
    """The ticks at which the world's log says ``<robot> <what> ... at tick N``."""
    found = []
    for line in log_text.splitlines():
        if f"] {robot} {what}" in line and " at tick " in line:
            found.append(int(line.rsplit(" at tick ", 1)[1].split()[0]))
    return found


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_host_cut_off_for_3_s_rejoins_and_the_run_completes(tmp_path, mode):
    """c's host (and, in realtime, the recorder's) is cut off mid-run: the world marks c lost (its body holds), a and
    b go on; after the healing c's agent, which waited for the world, joins again and the run ends caught; the report
    names the partition; the recording holds every tick before and after it, and marks the gap."""
    run_id, report, rrd = f"part-{mode}", tmp_path / "world.json", tmp_path / "run.rrd"
    recorded = mode == "realtime"
    # realtime: about 8 s at 10 ticks a second; lockstep: as fast as the agents answer, so a and b may be home before
    # the healing, and the world then waits (the rejoin timeout) for c's agent alone
    if mode == "realtime":
        timing = ["--mode", "realtime", "--tick-period", "0.1", "--moving-step", "0.3", "--wait-for-recorder"]
    else:
        timing = ["--step-timeout", "0.5", "--moving-step", "0.02", "--max-ticks", "100000"]
    with hosts("W", "B", "C", "D") as net:
        where = f"tcp/{net.address('W')}:{PORT}"
        world_log = tmp_path / "world.log"
        world = net.spawn(
            "W",
            ["world", THREE, "--listen", f"tcp/0.0.0.0:{PORT}", "--run-id", run_id, "--report", str(report), *timing],
            world_log,
        )
        recorder = (
            net.spawn("D", ["record", "--connect", where, "--run-id", run_id, "--out", str(rrd)], tmp_path / "rec.log")
            if recorded
            else None
        )
        keys = str(credentials_of(run_id, WORLD, ["a", "b", "c"]).parent)  # the run's, copied to every host
        agents = {  # one host's share of the swarm each: a and b on B, c on C
            host: net.spawn(
                host,
                ["agents", "--connect", where, "--run-id", run_id, "--robots", robots, "--credentials", keys]
                + ["--logs", str(tmp_path / host)],
                tmp_path / f"agents-{host}.log",
            )
            for host, robots in (("B", "a,b"), ("C", "c"))
        }
        try:
            assert wait_for_text(world_log, "running:", timeout=60), world_log.read_text()[-2000:]
            time.sleep(2.0 if recorded else 0.5)  # lockstep runs as fast as the agents answer: a short run
            for host in ("C", "D"):
                net.cut(host)
            time.sleep(PARTITION)
            for host in ("C", "D"):
                net.heal(host)
            healed_at, healed_epoch = time.monotonic(), time.time()
            assert world.wait(timeout=120) == 0, world_log.read_text()[-3000:]
            for host, share in agents.items():
                assert share.wait(timeout=30) == 0, (tmp_path / f"agents-{host}.log").read_text()[-2000:]
            if recorder is not None:
                assert recorder.wait(timeout=60) == 0, (tmp_path / "rec.log").read_text()[-2000:]
        finally:
            stop(world, *agents.values(), *([recorder] if recorder else []))
        print(f"run ended {time.monotonic() - healed_at:.1f} s after the healing")
    data = json.loads(report.read_text())
    by_id = {r["id"]: r for r in data["robots"]}
    text = world_log.read_text()
    c_log = (tmp_path / "C" / "agent-c.log").read_text()
    assert "[agents] c: exit 0, the run ended" in (tmp_path / "agents-C.log").read_text()
    assert data["outcome"] == "caught" and all(r["caught"] for r in data["robots"]), text[-2000:]
    assert data["collisions"] == {"obstacle": 0, "robot": 0}
    c = by_id["c"]
    assert len(c["lost_ticks"]) == 1 and len(c["rejoin_ticks"]) == 1, c
    assert c["joins"] == 2 and c["rejoin_ticks"][0] > c["lost_ticks"][0]
    assert ticks_of(text, "c", "lost") == c["lost_ticks"] and ticks_of(text, "c", "rejoined") == c["rejoin_ticks"]
    assert "the world is back after" in c_log and "rejoined run" in c_log, c_log
    for other in ("a", "b"):
        assert by_id[other]["joins"] == 1 and not by_id[other]["lost_ticks"], by_id[other]
    print(f"{mode}: c lost at tick {c['lost_ticks'][0]}, rejoined at tick {c['rejoin_ticks'][0]}")
    if mode == "realtime":  # ticks of 0.1 s: the world's tick at the healing, from when it noticed c gone
        healed_tick = c["lost_ticks"][0] + (healed_epoch - c["lost_at"][0]) / 0.1
        print(f"rejoined {c['rejoin_ticks'][0] - healed_tick:.1f} ticks after the healing")
    if recorded:
        check_the_recording_has_the_gap(tmp_path, rrd, data["ticks"])


def check_the_recording_has_the_gap(home, rrd, last_tick):
    rr = pytest.importorskip("rerun")
    pytest.importorskip("datafusion", reason="reading .rrd back needs rerun-sdk[catalog] (the test extra)")
    from tests.integration.test_recording import rerun_cli

    frame = rr.chunk.RrdReader(str(rrd)).stream().collect().reader(index="tick", contents="/**").to_pandas()
    ticks = sorted(set(frame[["tick", "/world/robots/bodies:Ellipses2D:centers"]].dropna()["tick"]))
    missing = sorted(set(range(int(last_tick) + 1)) - set(ticks))
    events = frame["/events:TextLog:text"].dropna().explode().astype(str)
    print(f"recording: {len(ticks)} of {int(last_tick) + 1} ticks, missing {missing[0]}-{missing[-1]}")
    assert missing and missing[-1] - missing[0] + 1 == len(missing), missing  # one gap: the partition
    assert ticks[0] == 0 and ticks[-1] == last_tick
    assert events.str.contains(f"recorder missed the state of ticks {missing[0]}-{missing[-1]}").any()
    verified = rerun_cli(home, "rrd", "verify", str(rrd))
    assert verified.returncode == 0, verified.stderr[-1000:]
