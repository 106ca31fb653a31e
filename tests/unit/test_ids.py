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


def test_ranges_and_ids_expand_in_order_with_the_padding_of_the_first():
    from swarm.ids import id_ranges

    assert id_ranges("r0-r3,c") == ["r0", "r1", "r2", "r3", "c"]
    assert id_ranges("r08-r11") == ["r08", "r09", "r10", "r11"]
    assert id_ranges("left-arm,r0-x3") == ["left-arm", "r0-x3"]  # ids may hold a '-': not ranges of one prefix


@pytest.mark.parametrize(
    "text, reason",
    [
        ("r5-r2", "'r5-r2' runs backwards"),
        ("r 1", "'r 1' is neither an id nor a range"),
        ("", "'' is neither an id nor a range"),
        ("r1,r0-r2", "r1 is named twice"),
        ("r0-r999999", "names more than 100000 ids"),
    ],
)
def test_a_bad_list_of_ids_is_named(text, reason):
    from swarm.ids import id_ranges

    with pytest.raises(ValueError, match=reason):
        id_ranges(text)
