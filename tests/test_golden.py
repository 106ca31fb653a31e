"""Seeded trajectories of every shipped scenario stay bit-identical, in-process and over Zenoh (tests/golden/)."""

import json

import numpy as np
import pytest

from tests.golden_trajectories import case_id, cases, compute, digest, load
from tests.procs import ROOT, spawn, stop

GOLDEN = load()


def test_the_golden_file_covers_every_case():
    assert sorted(GOLDEN) == sorted(case_id(*case) for case in cases())


@pytest.mark.parametrize("case", cases(), ids=lambda case: case_id(*case))
def test_in_process_trajectories_equal_the_golden_ones(case):
    assert compute(*case) == GOLDEN[case_id(*case)]


# Over Zenoh: one process per robot, so a few scenarios that together cover one robot, a swarm and a moving target.
ZENOH_CASES = [
    ("scenarios/paper.toml", "soma"),
    ("scenarios/pursuit.toml", "soma"),
    ("tests/scenarios/three.toml", "soma"),
    ("scenarios/crowd.toml", "orca"),
    ("scenarios/circle-swap-8.toml", "soma"),
]


@pytest.mark.parametrize("scenario,planner", ZENOH_CASES, ids=[f"{s.rsplit('/', 1)[1]}-{p}" for s, p in ZENOH_CASES])
def test_zenoh_lockstep_trajectories_equal_the_golden_ones(tmp_path, scenario, planner):
    report = tmp_path / "run.json"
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
        ]
    )
    try:
        assert run.wait(timeout=240) == 0
    finally:
        stop(run)
    data = json.loads(report.read_text())
    expected = GOLDEN[case_id(scenario, planner, None, None)]
    trajectories = {robot: np.array(path, dtype=float) for robot, path in data["trajectories"].items()}
    assert {"ticks": data["ticks"], "outcome": data["outcome"], "sha256": digest(trajectories)} == expected
