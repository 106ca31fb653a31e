"""A robot agent process (``swarm agent``): the agent's rules (:class:`swarm.session.agent.AgentCore`) over Zenoh.
The planner is the same core object the in-process bench uses, built from the configuration the world sends at
join, with the same seeded random stream."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

from swarm import defaults
from swarm.defaults import Exit
from swarm.log import line_logger
from swarm.planning.planners import Planner
from swarm.process.credentials import Credentials
from swarm.process.preload import preload, wait_for
from swarm.process.signals import stop_signals
from swarm.protocol import JoinOk
from swarm.session.agent import AgentCore, AgentSettings, run_agent
from swarm.session.transport import ThreadInbox

KERNEL = "swarm.planning.planners.soma"  # its warm_up() loads the compiled SOMA kernel by planning once

__all__ = ["AgentOptions", "run_agent_process"]


@dataclass(frozen=True)
class AgentOptions:
    connect: str
    settings: AgentSettings
    join_timeout: float = defaults.JOIN_TIMEOUT  # seconds to find the world and join
    world_grace: float = defaults.WORLD_GRACE
    zenoh_config: str | None = None
    credentials: Credentials | None = None  # this robot's user and password; None: an insecure run


def schedule_as_batch() -> None:
    """Run this agent under Linux's SCHED_BATCH (no privilege needed; ``SWARM_AGENT_SCHED=normal`` keeps the default
    policy): a batch task that wakes does not preempt the task running, so where agents outnumber cores each plans
    its tick through instead of being cut off by the next agent's ``sense`` (and resuming with cold caches). The
    threads started later (Zenoh's, the callbacks') inherit it; the world keeps the normal policy, so its wake-ups
    still preempt an agent. Measured (``swarm perf tick --robots 100 --ticks 300``, 13 alternated pairs on 2 cores):
    tick p50 7 % lower (median of the pairs' ratios; 11 of 13 pairs faster)."""
    if os.environ.get("SWARM_AGENT_SCHED", "batch") != "batch" or not hasattr(os, "SCHED_BATCH"):
        return
    try:
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
    except OSError:  # a sandbox that forbids it: the default policy
        pass


def run_agent_process(
    options: AgentOptions,
    *,
    driver: Callable[[JoinOk], Planner] | None = None,
    log: Callable[[str], None] | None = None,
) -> int:
    """Drive one robot until the run ends; the exit code. ``driver`` builds what answers each observation from the
    join reply (default: the scenario's planner; the ROS 2 bridge passes its own); ``log`` writes one line."""
    # Zenoh only here: the agent template imports this module before it forks, and must never load Zenoh
    from swarm.process.zenoh_transport import (
        SessionRefused,
        ZenohTransport,
        agent_config,
        refusal,
        use_one_runtime_thread,
    )

    inbox = ThreadInbox()
    stopping: list[int] = []

    def on_signal(signum: int) -> None:
        stopping.append(signum)
        inbox.put(("stop", None))

    robot = options.settings.robot
    log = log or line_logger(f"agent {robot}")
    ours = driver is None  # our planners never wait on the network: answer where a sense arrives, one Zenoh thread
    if ours:
        schedule_as_batch()
        use_one_runtime_thread()
        # the compiled SOMA kernel (numba: ~0.5 s to load, 3-4 s to compile once per machine) loads while the session
        # opens, and is ready before we join: a robot's first plan is as fast as the others (a forked agent has it)
        preload(KERNEL, "warm_up")
    with stop_signals(on_signal):
        try:
            transport = ZenohTransport.open(
                lambda: agent_config(options.connect, options.zenoh_config, options.credentials),
                retry_for=options.join_timeout,
                should_stop=lambda: bool(stopping),
                probe=options.connect,
            )
        except SessionRefused:
            log(refusal(options.connect, options.credentials))
            return Exit.REFUSED
        except ConnectionError as exc:
            refused = f" (or it refused {options.credentials.user}'s credentials)" if options.credentials else ""
            log(f"cannot reach {options.connect}{refused}: {exc}")
            return Exit.INTERRUPTED if stopping else Exit.UNREACHABLE
        try:
            if ours:
                try:
                    wait_for(KERNEL)
                except Exception as exc:  # e.g. no writable cache directory, a broken numba install
                    log(f"cannot load the compiled SOMA kernel ({KERNEL}): {type(exc).__name__}: {exc}")
                    return Exit.FAILED
            core = AgentCore(options.settings, driver=driver)
            return run_agent(
                core,
                transport,
                inbox,
                join_timeout=options.join_timeout,
                world_grace=options.world_grace,
                log=log,
                answer_on_arrival=ours,
            )
        finally:
            transport.close()
