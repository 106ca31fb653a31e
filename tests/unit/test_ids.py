"""A choice of robots (``--maps``): all, some by id, or the first few."""

import pytest

from swarm.ids import chosen

ROBOTS = [f"r{k}" for k in range(12)]


def test_no_choice_is_the_first_few_all_is_every_one_and_named_ones_keep_the_runs_order():
    assert chosen(ROBOTS, None, 8) == ROBOTS[:8]
    assert chosen(ROBOTS[:3], None, 8) == ROBOTS[:3]
    assert chosen(ROBOTS, "all", 8) == ROBOTS
    assert chosen(ROBOTS, "r11,r3,r3", 8) == ["r3", "r11"]


def test_a_robot_the_run_lacks_is_named():
    with pytest.raises(ValueError, match="no robot r99"):
        chosen(ROBOTS, "r0,r99", 8)
