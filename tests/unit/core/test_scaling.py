import numpy as np
import pytest

from swarm.core.scaling import GAP, scale_robots
from swarm.core.scenario import ScenarioError, load_scenario, parse_scenario
from tests.support.procs import ROOT, SCENARIOS


def test_fewer_keeps_the_first_robots():
    s = load_scenario(ROOT / "tests" / "scenarios" / "three.toml")
    assert [r.id for r in scale_robots(s, 2).robots] == ["a", "b"]


def test_more_adds_copies_on_a_grid_with_room_around_each():
    s = load_scenario(SCENARIOS / "paper.toml")
    scaled = scale_robots(s, 12)
    robots = scaled.robots
    assert [r.id for r in robots] == ["r0"] + [f"r{k}" for k in range(1, 12)]
    assert robots[0] == s.robots[0]
    starts = np.array([r.start for r in robots])
    for i in range(len(robots)):
        for j in range(i):
            assert np.hypot(*(starts[i] - starts[j])) >= 2 * 0.8 + GAP - 1e-9
        for o in s.obstacles:
            assert np.hypot(*(starts[i] - o.motion.position(0.0))) >= 0.8 + o.radius + GAP - 1e-9
    assert all(r.target == "target" and r.planner_params == robots[0].planner_params for r in robots)
    xmin, ymin, xmax, ymax = s.bounds
    assert ((starts >= [xmin + 0.8, ymin + 0.8]) & (starts <= [xmax - 0.8, ymax - 0.8])).all()


def test_targets_are_dealt_in_turn():
    s = load_scenario(ROOT / "tests" / "scenarios" / "three.toml")
    added = scale_robots(s, 9).robots[3:]
    assert [r.target for r in added] == ["ta", "tb", "tc"] * 2


def test_no_room_is_a_clear_error():
    text = (
        'bounds = [0, 0, 3, 3]\n[[robots]]\nid = "a"\nstart = [1, 1]\nradius = 0.5\nsensor_range = 1\n'
        "moving_step = 0.1\n"
    )
    with pytest.raises(ScenarioError, match="only room for"):
        scale_robots(parse_scenario(text), 50)
