"""A reactive crowd over Zenoh: the world process steps CrowdNav's humans as the in-process run does, so a seeded
lockstep run gives the robot's trajectory bit for bit, in both the invisible and the visible setting."""

import numpy as np
import pytest

import swarm
from tests.support.procs import SCENARIOS


@pytest.mark.parametrize("name", ["crowdnav-circle.toml", "crowdnav-circle-visible.toml"])
def test_a_crowd_run_over_zenoh_is_the_in_process_run(tmp_path, name):
    scenario = swarm.load(SCENARIOS / name)
    here = swarm.run(scenario, seed=1007)
    there = swarm.run(scenario, seed=1007, processes=True, workdir=tmp_path, timeout=120)
    assert there.outcome == here.outcome and there.ticks == here.ticks
    assert np.array_equal(there.trajectories["robot"], here.trajectories["robot"])
    assert there.collisions == here.collisions
