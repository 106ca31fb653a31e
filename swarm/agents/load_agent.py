"""The load of ``swarm perf world``: one process that joins an insecure run as every robot and answers every
``sense`` with a command (:class:`swarm.session.swarm_load.SwarmLoad`), so that the world's own capacity is what a run
measures. Run as ``python -m swarm.agents.load_agent --connect ENDPOINT --run-id ID``; it leaves when the run ends, when
the world goes, or after ``--timeout`` seconds.

It needs an ``--insecure`` world: with credentials every robot is its own Zenoh user, each session logs in as one
user, and the access rules let a robot's user read and drive only that robot (and the ``world`` user only look for
a world), so one session could not drive them all."""

from __future__ import annotations

import argparse
import os
import queue
import sys
import time
from collections.abc import Sequence

from swarm.defaults import Exit
from swarm.log import say
from swarm.process.signals import stop_signals
from swarm.process.zenoh_transport import ZenohTransport, agent_config
from swarm.session.swarm_load import SwarmLoad
from swarm.session.transport import Sample

__all__ = ["main"]


def _log(text: str) -> None:
    say(f"[load] {text}")


def _ask(transport: ZenohTransport, key: str, payload: bytes | None, until: float) -> bytes | None:
    """The first reply to a get on ``key``, asking again until ``until`` (the queryable may not be up yet)."""
    while time.monotonic() < until:
        replies = transport.get(key, payload, timeout=1.0)
        if replies:
            return replies[0]
        time.sleep(0.1)
    return None


def run(connect: str, run_id: str, join_timeout: float, timeout: float) -> int:
    started = time.monotonic()
    load = SwarmLoad(run_id, pid=os.getpid())
    keys = load.keys
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    try:
        transport = ZenohTransport.open(lambda: agent_config(connect), retry_for=join_timeout)
    except ConnectionError as exc:
        _log(f"cannot reach {connect}: {exc}")
        return Exit.UNREACHABLE
    with stop_signals(lambda signum: inbox.put(None)):
        try:
            transport.subscribe(keys.status, lambda s: inbox.put(("status", s)), limit=1 << 24)
            transport.subscribe(keys.every("sense"), lambda s: inbox.put(("sense", s)), limit=1 << 24)
            transport.watch_tokens(keys.world_alive, lambda key, present: None if present else inbox.put(None))
            until = started + join_timeout
            info = _ask(transport, keys.info, None, until)
            if info is None:
                _log(f"no world answered on {keys.info} within {join_timeout:g} s")
                return Exit.UNREACHABLE
            robots = load.learn(info)
            for robot in robots:
                reply = _ask(transport, keys.join(robot), load.join_request(robot), until)
                if reply is None or not load.joined(robot, reply):
                    _log(f"could not join {robot}: {reply[:200] if reply else 'no reply'}")
                    return Exit.REFUSED
                transport.declare_token(keys.alive(robot))
            _log(f"joined {len(robots)} robot(s) in {time.monotonic() - started:.1f} s")
            # blocking puts: a thousand commands leave in one burst over this one link, and none may be dropped
            puts = {keys.cmd(r): transport.publisher(keys.cmd(r), reliable=True) for r in robots}
            return _answer(load, inbox, puts, started + timeout)
        finally:
            transport.close()


def _answer(load: SwarmLoad, inbox: queue.SimpleQueue, puts: dict, deadline: float) -> int:
    """Answer what arrived, in batches (everything that waits in the inbox at once), until the run ends."""
    while not load.ended:
        try:
            item = inbox.get(timeout=max(0.0, min(1.0, deadline - time.monotonic())))
        except queue.Empty:
            if time.monotonic() >= deadline:
                _log("timed out")
                return Exit.FAILED
            continue
        batch: list[Sample] = []
        while item is not None:
            kind, sample = item
            if kind == "status":
                load.status(sample.payload)
            elif isinstance(sample.payload, bytes):
                batch.append(sample)
            try:
                item = inbox.get_nowait()
            except queue.Empty:
                break
        for key, payload in load.answer((s.key, s.payload) for s in batch):
            puts[key](payload)
        if item is None:
            break  # stopped, or the world is gone
    _log(f"answered {load.answered} sense message(s)")
    return Exit.OK


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m swarm.agents.load_agent", description=__doc__.split("\n\n")[0])
    parser.add_argument("--connect", required=True, help="the world's endpoint, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--run-id", required=True)
    parser.add_argument("--join-timeout", type=float, default=60.0, help="seconds to find the world and join")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds before giving up on the run")
    args = parser.parse_args(argv)
    return run(args.connect, args.run_id, args.join_timeout, args.timeout)


if __name__ == "__main__":
    sys.exit(main())
