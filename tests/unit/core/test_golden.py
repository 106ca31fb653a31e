"""Seeded trajectories of every shipped scenario stay bit-identical, in-process and over Zenoh (tests/golden/)."""

import multiprocessing
import os
from concurrent.futures import ProcessPoolExecutor

import pytest

from tests.support.golden_trajectories import case_id, cases, compute, load

GOLDEN = load()


def _compute(case: tuple) -> dict:
    return compute(*case)


@pytest.fixture(scope="module")
def computed() -> dict[str, dict]:
    """Every case's run, computed once on every core (spawned workers: the runs are independent and pure)."""
    every = cases()
    workers = max(1, min(len(every), os.cpu_count() or 1))
    with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return dict(zip((case_id(*case) for case in every), pool.map(_compute, every)))


def test_the_golden_file_covers_every_case():
    assert sorted(GOLDEN) == sorted(case_id(*case) for case in cases())


@pytest.mark.parametrize("case", cases(), ids=lambda case: case_id(*case))
def test_in_process_trajectories_equal_the_golden_ones(case, computed):
    assert computed[case_id(*case)] == GOLDEN[case_id(*case)]


def test_a_worker_computes_what_this_process_does():
    case = ("scenarios/paper.toml", "soma", 5, 0.4)
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        assert pool.submit(_compute, case).result(timeout=120) == compute(*case) == GOLDEN[case_id(*case)]
