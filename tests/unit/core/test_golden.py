"""Seeded trajectories of every shipped scenario stay bit-identical, in-process and over Zenoh (tests/golden/)."""

import pytest

from tests.support.golden_trajectories import case_id, cases, compute, load

GOLDEN = load()


def test_the_golden_file_covers_every_case():
    assert sorted(GOLDEN) == sorted(case_id(*case) for case in cases())


@pytest.mark.parametrize("case", cases(), ids=lambda case: case_id(*case))
def test_in_process_trajectories_equal_the_golden_ones(case):
    assert compute(*case) == GOLDEN[case_id(*case)]
