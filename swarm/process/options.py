"""The options of a run, one type per group of flags that several processes share: each is built from a parsed
command line (``from_args``) and turned back into the flags a child process is started with (``to_argv``), so a
flag's name and its value's spelling live here alone. The flags themselves are declared once, in swarm.cli.flags.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from swarm import defaults

__all__ = ["RunOptions", "ScenarioFacts", "ScenarioOverrides", "Timing"]


@dataclass(frozen=True)
class ScenarioOverrides:
    """What the command line changes in a scenario: ``--planner --seed --moving-step --robots --max-ticks`` (None:
    the scenario's own). ``max_ticks`` is the override only; the scenario's resulting max ticks are
    :class:`ScenarioFacts`'."""

    planner: str | None = None
    seed: int | None = None
    moving_step: float | None = None
    robots: int | None = None
    max_ticks: int | None = None

    @classmethod
    def from_args(cls, args: Any) -> ScenarioOverrides:
        """From a parsed command line (a verb without one of these flags leaves it None)."""
        return cls(**{name: getattr(args, name, None) for name in cls.__dataclass_fields__})

    def to_argv(self) -> list[str]:
        argv = [] if self.planner is None else ["--planner", self.planner]
        for flag, value in (
            ("--seed", self.seed),
            ("--moving-step", self.moving_step),
            ("--robots", self.robots),
            ("--max-ticks", self.max_ticks),
        ):
            if value is not None:
                argv += [flag, repr(value)]
        return argv


@dataclass(frozen=True)
class Timing:
    """How a run ticks and how long it waits: ``--mode --tick-period --step-timeout --join-timeout
    --rejoin-timeout`` (rejoin None: the join timeout)."""

    mode: str = "lockstep"
    tick_period: float = defaults.TICK_PERIOD
    step_timeout: float = defaults.STEP_TIMEOUT
    join_timeout: float = defaults.JOIN_TIMEOUT
    rejoin_timeout: float | None = None

    @classmethod
    def from_args(cls, args: Any) -> Timing:
        return cls(**{name: getattr(args, name) for name in cls.__dataclass_fields__})

    def to_argv(self) -> list[str]:
        argv = ["--mode", self.mode, "--tick-period", repr(self.tick_period)]
        argv += ["--step-timeout", repr(self.step_timeout), "--join-timeout", repr(self.join_timeout)]
        return argv + ([] if self.rejoin_timeout is None else ["--rejoin-timeout", repr(self.rejoin_timeout)])


@dataclass(frozen=True)
class ScenarioFacts:
    """The scenario as the world will run it (its overrides applied): who to start agents for, how long it may
    last. Known to whoever loaded the scenario; the launcher itself never loads one."""

    robot_ids: tuple[str, ...]
    max_ticks: int

    @classmethod
    def of(cls, scenario: Any) -> ScenarioFacts:
        return cls(tuple(r.id for r in scenario.robots), scenario.max_ticks)


@dataclass(frozen=True)
class RunOptions:
    """``swarm run``'s options (swarm.process.launcher)."""

    scenario: str
    overrides: ScenarioOverrides = field(default_factory=ScenarioOverrides)
    timing: Timing = field(default_factory=Timing)
    report: str | None = None
    listen: str | None = None
    trajectories: bool = False
    external: tuple[str, ...] = ()
    record: str | None = None
    run_id: str | None = None
    viewer: bool = False
    map_every: int = defaults.MAP_EVERY
    maps: str | None = None  # whose imaginary maps to record (swarm.ids.chosen; None: the first few)
    extra_world_args: tuple[str, ...] = ()
    extra_agent_args: tuple[str, ...] = ()
    credentials: str | None = None  # a directory to keep the run's credentials in (default: a private one, removed)
    insecure: bool = False  # no credentials: anyone on the network may join, drive or forge
    agent_start: str = "fork"  # fork: from the agent template (swarm.agents.template); spawn: each its own process
    teleop: str | None = None  # the robot driven from this terminal's keyboard (``swarm teleop``) instead of its agent

    @classmethod
    def from_args(cls, args: Any) -> RunOptions:
        """From ``swarm run``'s parsed command line."""
        return cls(
            scenario=args.scenario,
            overrides=ScenarioOverrides.from_args(args),
            timing=Timing.from_args(args),
            report=args.report,
            listen=args.listen,
            trajectories=args.trajectories,
            external=tuple(args.external),
            record=args.record,
            run_id=args.run_id,
            viewer=args.viewer,
            map_every=defaults.MAP_EVERY if args.map_every is None else args.map_every,
            maps=args.maps,
            credentials=args.credentials,
            insecure=args.insecure,
            teleop=getattr(args, "teleop", None),
        )

    def to_argv(self) -> list[str]:
        """The flags ``swarm world`` shares with ``swarm run``, as the run's world is started with them."""
        return self.timing.to_argv() + self.overrides.to_argv() + (["--trajectories"] if self.trajectories else [])
