import math

import numpy as np

from swarm.analysis.floor import steps_floor
from swarm.core.scenario import parse_scenario

OPEN = """
bounds = [0, 0, 30, 30]
max_ticks = 100
[[robots]]
id = "r"
start = [2, 2]
radius = 0.5
sensor_range = 2
moving_step = 0.5
[[targets]]
id = "t"
start = [12, 2]
"""


def test_open_field_floor_is_the_straight_line():
    result = steps_floor(parse_scenario(OPEN), resolution=0.05)
    assert result.ticks == math.ceil((10 - 0.5) / 0.5)
    steps = np.hypot(*np.diff(result.path, axis=0).T)
    assert steps.max() <= 0.5 + 1e-9


def test_a_wall_costs_a_detour_and_an_unreachable_target_is_none():
    wall = OPEN + "".join(
        f'[[obstacles]]\nid = "w{k}"\nstart = [7, {y}]\nradius = 0.6\n' for k, y in enumerate(np.arange(0.0, 9.0, 1.0))
    )
    detour = steps_floor(parse_scenario(wall), resolution=0.1)
    assert detour.ticks is not None and detour.ticks > 19
    sealed = OPEN + "".join(
        f'[[obstacles]]\nid = "w{k}"\nstart = [7, {y}]\nradius = 0.6\n' for k, y in enumerate(np.arange(0.0, 31.0, 1.0))
    )
    assert steps_floor(parse_scenario(sealed), resolution=0.1).ticks is None
