"""Lockstep runs over Zenoh give the golden trajectories, bit for bit."""

import json

import numpy as np
import pytest

from tests.support.golden_trajectories import case_id, digest, load
from tests.support.procs import ROOT, spawn, stop

GOLDEN = load()

# Over Zenoh: one process per robot, so a few cases that together cover one robot, a swarm, a moving target, a
# baseline planner and the paper's Monte-Carlo setting: (scenario, planner, seed, moving step).
ZENOH_CASES = [
    ("scenarios/paper.toml", "soma", None, None),
    ("scenarios/paper.toml", "soma", 5, 0.4),
    ("scenarios/pursuit.toml", "soma", None, None),
    ("tests/scenarios/three.toml", "soma", None, None),
    ("scenarios/crowd.toml", "orca", None, None),
    ("scenarios/circle-swap-8.toml", "soma", None, None),
    ("scenarios/corridor.toml", "soma", None, None),  # walls: shapes on the wire
    ("scenarios/paper-lidar.toml", "soma", None, None),  # scans on the wire
    ("scenarios/mixed.toml", "soma", None, None),  # unicycle and Ackermann robots, headings on the wire
    ("scenarios/warehouse.toml", "soma", None, None),  # a map's surface on the wire
]


@pytest.mark.parametrize("case", ZENOH_CASES, ids=lambda case: case_id(*case))
def test_zenoh_lockstep_trajectories_equal_the_golden_ones(tmp_path, case):
    scenario, planner, seed, moving_step = case
    report = tmp_path / "run.json"
    overrides = (["--seed", str(seed)] if seed is not None else []) + (
        ["--moving-step", str(moving_step)] if moving_step is not None else []
    )
    run = spawn(
        [
            "run",
            str(ROOT / scenario),
            "--planner",
            planner,
            "--trajectories",
            "--report",
            str(report),
            "--step-timeout",
            "30",
            *overrides,
        ]
    )
    try:
        assert run.wait(timeout=240) == 0
    finally:
        stop(run)
    data = json.loads(report.read_text())
    assert all(r["missed_ticks"] == 0 for r in data["robots"])
    trajectories = {robot: np.array(path, dtype=float) for robot, path in data["trajectories"].items()}
    assert {"ticks": data["ticks"], "outcome": data["outcome"], "sha256": digest(trajectories)} == GOLDEN[
        case_id(*case)
    ]
