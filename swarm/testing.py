"""``swarm.testing``: a pytest plugin for testing your own agent against a scenario (installed with the package,
loaded by pytest through its ``pytest11`` entry point).

A test asks the ``swarm_run`` fixture for a run: a world for the scenario on a free loopback port (authenticated,
as every run is by default), your agent's command for the robots you name and our SOMA agents for the others, every
process under a timeout and stopped at the end, whatever happens. It returns a :class:`swarm.Result`: the world's
report, each robot's record and trajectory, and assertions that say what went wrong::

    def test_my_agent_catches_the_paper_target(swarm_run):
        result = swarm_run("scenarios/paper.toml", agents={"r0": "python my_agent.py --connect {connect} "
                           "--run-id {run_id} --robot {robot} --credentials {credentials}"})
        result.assert_caught()
        result.assert_no_collision()
        result.assert_ticks(at_most=300)

The command is a string (split as a shell would, without a shell) or a list; ``{connect}``, ``{run_id}``,
``{robot}`` and ``{credentials}`` (the robot's own credentials file) are filled in. ``in_process=True`` runs the
scenario with its planners in this process instead (no network). Outside a fixture, ``swarm.run(...,
processes=True)`` does the same.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import pytest

from swarm.result import Result
from swarm.runs import RunError, run

__all__ = ["swarm_run"]


@pytest.fixture
def swarm_run(tmp_path):
    """``swarm_run(scenario, agents={robot: command}, **options) -> swarm.Result``: :func:`swarm.run` with
    processes (``in_process=True``: without), its logs and files under the test's ``tmp_path``; every process it
    started is stopped when the call returns. A run that cannot be made raises :class:`swarm.RunError`."""
    count = iter(range(1_000_000))

    def run_one(
        scenario: str | Path,
        agents: Mapping[str, str | Sequence[str]] | None = None,
        *,
        in_process: bool = False,
        **options,
    ) -> Result:
        if in_process:
            if agents:
                raise RunError("in_process runs use the scenario's planners: give agents=None")
            return run(scenario, **options)
        options.setdefault("workdir", tmp_path / f"run-{next(count)}")
        return run(scenario, processes=True, agents=agents, **options)

    return run_one
