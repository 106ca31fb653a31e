from pathlib import Path

import numpy as np
import pytest

from swarm.cli import main
from swarm.core.motion import ExprMotion, LinearMotion, StaticMotion, WaypointMotion
from swarm.core.scenario import ScenarioError, load_scenario, parse_scenario
from tests.support.procs import ROOT, SCENARIOS

ROOT_DOCS = Path(__file__).resolve().parents[3] / "docs"
BAD = sorted((ROOT / "tests" / "bad_scenarios").glob("*.toml"))


def expectation(path: Path) -> str:
    first = path.read_bytes().split(b"\n", 1)[0].decode()
    assert first.startswith("# expect: "), path
    return first[len("# expect: ") :]


def test_there_are_many_malformed_files():
    assert len(BAD) >= 30


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_malformed_scenario_gives_one_clear_line(path):
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path) + ":")
    assert expectation(path) in message


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_cli_exit_code_2_without_traceback(path, capsys):
    assert main(["validate", str(path)]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in captured.err
    assert expectation(path) in lines[0]


def test_validate_checks_every_file_and_gives_one_line_each(tmp_path, capsys):
    # found by a tester from the docs alone: validate stopped at the first bad file
    good = ROOT / "scenarios" / "paper.toml"
    assert main(["validate", str(BAD[0]), str(good), str(BAD[1]), str(tmp_path / "missing.toml")]) == 2
    captured = capsys.readouterr()
    errors, oks = captured.err.strip().splitlines(), captured.out.strip().splitlines()
    assert [line.split(": ")[0] for line in errors] == [str(BAD[0]), str(BAD[1]), str(tmp_path / "missing.toml")]
    assert len(oks) == 1 and oks[0].startswith(f"{good}: ok:")
    assert main(["validate", str(good), str(good)]) == 0


def test_paper_scenario_matches_the_paper(paper_path):
    s = load_scenario(paper_path)
    robot = s.robots[0]
    assert robot.start == (1.0, 1.0) and robot.radius == 0.8 and robot.sensor_range == 3.5 and robot.moving_step == 0.3
    p = robot.planner_params
    assert (p.pop_size, p.migrations, p.path_length, p.prt, p.step) == (40, 10, 2.7, 0.1, 0.11)
    table1 = {
        "1": (3, 10, 2.1),
        "2": (17, 8, 2.4),
        "3": (8, 22, 2.0),
        "4": (34, 10, 2.3),
        "5": (15, 3, 2.0),
        "6": (15, 17, 1.8),
        "7": (8, 16, 2.2),
        "8": (25, 4, 2.5),
        "9": (13, 26, 2.3),
    }
    assert [o.id for o in s.obstacles] == list(table1)
    for o in s.obstacles:
        x, y, r = table1[o.id]
        assert o.radius == r
        # Table 2 offsets are zero at t = 0 except obstacle 4's y = cos(t/20), which starts at 1
        np.testing.assert_allclose(o.motion.position(0.0), (x, y + (1.0 if o.id == "4" else 0.0)), atol=1e-12)
    for o in s.obstacles[6:]:
        assert isinstance(o.motion, StaticMotion)
    # Table 2, obstacle 1 at t = 26 s: pos0 + (2 sin(t/13)^2 + t/20, -t/10)
    t = 26.0
    np.testing.assert_allclose(s.obstacles[0].motion.position(t), (3 + 2 * np.sin(t / 13) ** 2 + t / 20, 10 - t / 10))
    np.testing.assert_allclose(s.targets[0].motion.position(0.0), (25.0, 25.0))
    np.testing.assert_allclose(s.targets[0].motion.position(900.0), (24.0, 25 + 0.25 * np.sin(900 / 13) ** 2 - 1.2))


def test_every_shipped_scenario_is_valid_named_after_its_file_and_documented():
    documented = (ROOT_DOCS / "scenarios.md").read_text()
    shipped = sorted(SCENARIOS.glob("*.toml"))
    assert len(shipped) >= 8
    for path in shipped:
        scenario = load_scenario(path)
        assert scenario.name == path.stem and scenario.robots and scenario.description, path
        assert f"| `{path.name}` |" in documented, f"{path.name} is not in docs/scenarios.md"


def test_overrides():
    s = load_scenario(SCENARIOS / "paper.toml").with_overrides(seed=7, moving_step=0.4, max_ticks=50)
    assert s.seed == 7 and s.max_ticks == 50 and s.robots[0].moving_step == 0.4


MINIMAL = """
bounds = [0, 0, 100, 100]
[[robots]]
id = "a"
start = [1, 1]
radius = 0.5
sensor_range = 3
moving_step = 0.5
[[targets]]
id = "t"
start = [50, 50]
"""


def test_motions_parse():
    text = (
        MINIMAL
        + """
[[obstacles]]
id = "lin"
start = [10, 10]
radius = 1
motion = { type = "linear", velocity = [0.5, -0.25] }
[[obstacles]]
id = "way"
start = [0, 20]
radius = 1
motion = { type = "waypoints", points = [[10, 20], [10, 30]], speed = 2.0, loop = true }
[[obstacles]]
id = "still"
start = [30, 30]
radius = 1
"""
    )
    s = parse_scenario(text)
    lin, way, still = s.obstacles
    assert (
        isinstance(lin.motion, LinearMotion)
        and isinstance(way.motion, WaypointMotion)
        and isinstance(still.motion, StaticMotion)
    )
    np.testing.assert_allclose(lin.motion.position(4.0), (12.0, 9.0))
    np.testing.assert_allclose(way.motion.position(2.5), (5.0, 20.0))  # 5 m along the first leg
    np.testing.assert_allclose(way.motion.position(7.5), (10.0, 25.0))  # 5 m into the second leg
    perimeter = 10 + 10 + np.hypot(10, 10)
    np.testing.assert_allclose(way.motion.position(perimeter / 2.0), (0.0, 20.0), atol=1e-9)  # looped back to start
    np.testing.assert_allclose(still.motion.positions(np.arange(3.0)), [[30, 30]] * 3)
    assert s.robots[0].target == "t"  # the only target is the default


def test_expr_motion_pickles():
    import pickle

    motion = ExprMotion((1.0, 2.0), "t/2", "sin(t)")
    clone = pickle.loads(pickle.dumps(motion))
    np.testing.assert_allclose(clone.position(3.0), motion.position(3.0))


def test_several_targets_need_a_choice():
    text = MINIMAL + '[[targets]]\nid = "u"\nstart = [5, 5]\n'
    with pytest.raises(ScenarioError, match=r"robots\[0\].target: missing: several targets"):
        parse_scenario(text)


def test_warnings_when_the_papers_speed_assumption_is_broken():
    from swarm.core.scenario_checks import scenario_warnings

    for path in sorted(SCENARIOS.glob("*.toml")):
        warnings = scenario_warnings(load_scenario(path))
        if path.stem.startswith("crowdnav-"):  # CrowdNav's humans walk as fast as its robot, on purpose: one line
            assert len(warnings) == 1 and "5 crowd member(s) (h0, h1, h2, h3, h4) walk at up to 1 m/s" in warnings[0]
            continue
        assert warnings == [], path  # the library respects it
    slow = load_scenario(SCENARIOS / "paper.toml").with_overrides(moving_step=0.05)
    warned = {w.split(": ")[1].split(" reaches")[0] for w in scenario_warnings(slow)}
    assert {"obstacle 1", "obstacle 2"} <= warned and "obstacle 7" not in warned  # 7 is static
    fast_prey = parse_scenario(
        MINIMAL.replace("start = [50, 50]", 'start = [50, 50]\nmotion = { type = "linear", velocity = [0.6, 0.0] }')
    )
    assert any("target t reaches 0.6" in w for w in scenario_warnings(fast_prey))


def test_a_robot_that_starts_in_contact_with_a_body_is_warned_of():
    # found by a tester from the docs alone: a start inside a box validated silently (a map's cells are refused)
    from swarm.core.scenario_checks import scenario_warnings

    assert scenario_warnings(parse_scenario(MINIMAL)) == []
    boxed = MINIMAL + '[[obstacles]]\nid = "box"\nshape = "box"\nstart = [1.5, 1]\nsize = [2, 1]\n'
    disc = MINIMAL + '[[obstacles]]\nid = "o"\nstart = [1.8, 1]\nradius = 0.5\n'
    twins = MINIMAL.replace('id = "a"\nstart = [1, 1]', 'id = "a"\nstart = [1, 1]\ntarget = "t"') + (
        '[[robots]]\nid = "b"\nstart = [1.5, 1]\nradius = 0.5\nsensor_range = 3\nmoving_step = 0.5\n'
    )
    for text, body in ((boxed, "obstacle box"), (disc, "obstacle o"), (twins, "robot b")):
        warnings = scenario_warnings(parse_scenario(text))
        assert any(f"robot a starts in contact with {body} (depth" in w for w in warnings), (body, warnings)
    assert scenario_warnings(parse_scenario(disc.replace("start = [1.8, 1]", "start = [2.1, 1]"))) == []
