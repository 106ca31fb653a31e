"""The world's loop: subscribe to what the world needs, then hand each arrival to the :class:`WorldHost` and let it
do what is due, until the run ends. The same loop runs over Zenoh (the world process) and in memory (tests)."""

from __future__ import annotations

from collections.abc import Callable

from swarm import defaults
from swarm.core.kinds import Outcome
from swarm.protocol import UNKNOWN_ROBOT, encode
from swarm.session.budget import InputBudget
from swarm.session.events import CommandArrived, InfoAsked, JoinAsked, LivelinessChanged, RecorderSeen
from swarm.session.transport import Inbox, Sample, Transport
from swarm.session.world_host import WorldHost

__all__ = ["WorldConflict", "WorldLoop", "run_world"]


class WorldConflict(Exception):
    """Another world already serves this run id where this one would: two worlds would split the agents."""


class WorldLoop:
    def __init__(self, host: WorldHost, transport: Transport, inbox: Inbox, log: Callable[[str], None]):
        self.host, self.inbox, self.log = host, inbox, log
        keys = host.keys
        if transport.tokens(keys.world_alive, timeout=1.0):
            raise WorldConflict(f"a world for run {keys.run_id!r} is already alive on this network; not starting")
        # every callback only queues: it may run on a network thread
        transport.declare_token(keys.world_alive)
        transport.serve(keys.every("join"), lambda q: inbox.put(JoinAsked(q.key, q.payload, q.reply)))
        budget = InputBudget(defaults.INPUTS_PER_SECOND, inbox.clock, host.dropped)
        robots = set(host.drivers)

        def on_command(sample: Sample) -> None:
            robot = host.command_robot(sample.key)
            if budget.admit(robot if robot in robots else UNKNOWN_ROBOT):
                inbox.put(CommandArrived(sample.key, sample.payload, sample.attachment))

        transport.subscribe(keys.every("cmd"), on_command)
        transport.watch_tokens(keys.every("alive"), lambda key, present: inbox.put(LivelinessChanged(key, present)))
        transport.serve(keys.info, lambda q: inbox.put(InfoAsked(q.key, q.reply)))
        if host.settings.wait_for_recorder:
            transport.watch_tokens(keys.recorder_alive, lambda key, present: inbox.put(RecorderSeen(present)))

    def step(self) -> bool:
        """Do what is due, then handle one arrival (waiting for it until the next thing is due); False once the
        run has ended."""
        due = self.host.advance()
        if due is None:
            return False
        event = self.inbox.get(due - self.inbox.clock())
        if event is not None:
            self._handle(event)
        return True

    def _handle(self, event) -> None:
        """One bad input costs one rejected message, never the world's state or its life."""
        try:
            self.host.handle(event)
        except Exception as exc:  # a bug on one input must not take the run down
            self.log(f"error while handling {type(event).__name__}: {type(exc).__name__}: {exc}")
            answer = self.host.internal_error(type(exc).__name__, key=getattr(event, "key", ""))
            reply = getattr(event, "reply", None)
            if reply is not None:
                reply(encode(answer))

    def run(self) -> Outcome:
        while self.step():
            pass
        return self.host.outcome


def run_world(host: WorldHost, transport: Transport, inbox: Inbox, log: Callable[[str], None]) -> Outcome:
    """Run to the end; the outcome."""
    return WorldLoop(host, transport, inbox, log).run()
