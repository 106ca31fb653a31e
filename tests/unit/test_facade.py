"""``import swarm``: the flat façade (pinned, as httpx pins its own), what importing it loads, and in-process runs
and benches through it, with planners of one's own plugged in by name."""

import subprocess
import sys

import numpy as np
import pytest

import swarm
from tests.support.golden_trajectories import digest, load
from tests.support.procs import ROOT, SCENARIOS

PAPER = SCENARIOS / "paper.toml"


def test_the_facade_is_pinned():
    assert swarm.__all__ == [
        "Agent",
        "Bench",
        "Observation",
        "Plan",
        "Planner",
        "Result",
        "RobotBody",
        "RobotResult",
        "RunError",
        "Scan",
        "Scenario",
        "ScenarioError",
        "Sensed",
        "SensedShapes",
        "VelocityCommand",
        "World",
        "__version__",
        "bench",
        "load",
        "register_planner",
        "run",
    ]
    for name in swarm.__all__:
        assert getattr(swarm, name) is not None, name
    assert swarm.__version__ == "0.1.0"
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        swarm.nope  # noqa: B018


def test_importing_swarm_loads_neither_zenoh_nor_rerun_nor_pytest_nor_numba():
    code = "import sys, swarm; print(sorted({'zenoh', 'rerun', 'pytest', 'numba'} & set(sys.modules)))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert result.stdout.strip() == "[]", result.stdout + result.stderr


def test_a_run_gives_the_golden_trajectories_and_a_result():
    result = swarm.run(PAPER)
    golden = load()["paper/soma/seed=default"]
    assert (result.ticks, result.outcome, digest(result.trajectories)) == (
        golden["ticks"],
        golden["outcome"],
        golden["sha256"],
    )
    assert isinstance(result, swarm.Result) and result.caught and result.seed == 0
    assert result.collisions == {"obstacle": 0, "robot": 0}
    r0 = result.robots["r0"]
    assert isinstance(r0, swarm.RobotResult) and r0.caught and r0.catch_tick == result.ticks and r0.steps > 0
    assert result.trajectories["r0"].shape == (result.ticks + 1, 2)
    result.assert_caught().assert_no_collision().assert_ticks(at_most=result.ticks)
    with pytest.raises(AssertionError, match="took 214 ticks"):
        result.assert_ticks(at_most=10)


def test_load_takes_a_path_or_toml_text_and_the_same_overrides_as_the_command_line():
    scenario = swarm.load(PAPER, robots=3, seed=4, moving_step=0.4, max_ticks=50, planner="greedy")
    assert [r.id for r in scenario.robots] == ["r0", "r1", "r2"]
    assert scenario.seed == 4 and scenario.max_ticks == 50
    assert {r.moving_step for r in scenario.robots} == {0.4} and {r.planner for r in scenario.robots} == {"greedy"}
    from_text = swarm.load(PAPER.read_text(), seed=4)
    assert from_text.source == "<text>" and from_text.robots == swarm.load(PAPER, seed=4).robots
    assert swarm.run(from_text).trajectories["r0"].tobytes() == swarm.run(PAPER, seed=4).trajectories["r0"].tobytes()
    with pytest.raises(swarm.ScenarioError, match="no such file"):
        swarm.load("no/such.toml")
    with pytest.raises(swarm.ScenarioError, match="invalid TOML"):
        swarm.load("robots = [\n")
    with pytest.raises(swarm.ScenarioError, match="unknown planner 'nope'"):
        swarm.load(PAPER, planner="nope")
    with pytest.raises(TypeError, match="unknown override"):
        swarm.load(PAPER, speed=3)


def test_run_overrides_apply_to_a_loaded_scenario_and_seed_s_repeats_itself():
    scenario = swarm.load(PAPER)
    a, b = swarm.run(scenario, seed=3, moving_step=0.4), swarm.run(PAPER, seed=3, moving_step=0.4)
    assert a.seed == 3 and a.ticks == b.ticks and a.trajectories["r0"].tobytes() == b.trajectories["r0"].tobytes()
    with pytest.raises(swarm.RunError, match="needs processes=True"):
        swarm.run(PAPER, agents={"r0": "my-agent"})


def test_bench_gives_one_row_per_seed_and_the_summary():
    rows = swarm.bench(PAPER, runs=3, seed=10, moving_step=0.4)
    assert isinstance(rows, swarm.Bench) and [row["seed"] for row in rows] == [10, 11, 12]
    assert all(row["outcome"] == "caught" and row["steps"] > 0 for row in rows)
    assert rows.summary["runs"] == 3 and rows.summary["success_rate"] == 1.0
    single = swarm.run(PAPER, seed=11, moving_step=0.4)
    assert rows[1]["steps"] == single.ticks and rows[1]["min_clearance"] == single.min_clearance
    pandas = pytest.importorskip("pandas")
    frame = rows.to_pandas()
    assert isinstance(frame, pandas.DataFrame) and list(frame["seed"]) == [10, 11, 12]


def test_a_planner_of_ones_own_runs_by_module_and_class_name():
    result = swarm.run(PAPER, planner="examples.my_planner:Sidestep")
    result.assert_caught().assert_no_collision()
    assert {r.planner for r in swarm.load(PAPER, planner="examples.my_planner:Sidestep").robots} == {
        "examples.my_planner:Sidestep"
    }
    rows = swarm.bench(PAPER, runs=2, planner="examples.my_planner:Sidestep")
    assert [row["outcome"] for row in rows] == ["caught", "caught"]


def test_a_registered_planner_runs_by_its_name_and_registering_it_again_is_harmless(monkeypatch):
    import swarm.planning.planners.base as registry

    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))  # this test's planners stay its own

    @swarm.register_planner("test-straight")
    class Straight(swarm.Planner):
        def plan(self, observation: swarm.Observation) -> swarm.Plan:
            here = np.asarray(observation.position, dtype=float)
            if observation.target is None:
                return swarm.Plan(waypoint=here)
            offset = observation.target - here
            return swarm.Plan(waypoint=here + offset * min(1.0, self.body.moving_step / np.hypot(*offset)))

    swarm.register_planner("test-straight")(Straight)  # the same class again (a module imported twice)
    result = swarm.run(PAPER, planner="test-straight")
    assert result.ticks > 0 and result.collisions["obstacle"] > 0  # blind to obstacles, as written

    class Other(Straight):
        pass

    with pytest.raises(ValueError, match="registered twice"):
        swarm.register_planner("test-straight")(Other)


@pytest.mark.parametrize(
    "name, reason",
    [
        ("nope", "unknown planner 'nope' (known: greedy, orca, potential, soma; or give package.module:Class)"),
        ("nosuch.module:Thing", "cannot import nosuch.module (ModuleNotFoundError"),
        ("json:JSONDecoder", "is not a swarm.Planner subclass"),
        ("examples.my_planner:Nothing", "module examples.my_planner has no Nothing"),
        ("examples.my_planner:", "give package.module:Class"),
    ],
)
def test_a_planner_name_that_names_nothing_is_one_clear_line(name, reason):
    with pytest.raises(swarm.ScenarioError) as info:
        swarm.load(PAPER, planner=name)
    assert reason in str(info.value) and "\n" not in str(info.value)


NOISY = ROOT / "tests" / "scenarios" / "noisy.toml"  # lidar noise and dropout (r0), actuation noise (r1)


def test_one_seed_derives_every_random_stream():
    def paths(seed):
        result = swarm.run(NOISY, seed=seed, max_ticks=40)
        return {robot: path.tobytes() for robot, path in result.trajectories.items()}

    first, again, other = paths(5), paths(5), paths(6)
    assert first == again
    assert first["r0"] != other["r0"] and first["r1"] != other["r1"]  # the lidar's and the actuation's noise differ
    # a bench's run k is the run of seed k: its world noise follows the run's seed, not the scenario's
    rows = swarm.bench(NOISY, runs=2, seed=5, max_ticks=40)
    single = swarm.run(NOISY, seed=6, max_ticks=40)
    assert rows[1]["robots"]["r1"]["path_length"] == single.robots["r1"].path_length
    assert rows[0]["robots"]["r1"]["path_length"] != rows[1]["robots"]["r1"]["path_length"]


def test_a_scenario_names_a_plugin_planner_per_robot_with_typed_parameters():
    text = """max_ticks = 300
bounds = [-10.0, -10.0, 40.0, 40.0]
[robot_defaults]
radius = 0.5
sensor_range = 3.0
moving_step = 0.3
planner = { name = "soma", pop_size = 30 }
[[robots]]
id = "a"
start = [1.0, 1.0]
planner = "examples.my_planner:Sidestep"
[[robots]]
id = "b"
start = [3.0, 1.0]
planner = { name = "examples.my_planner:Sidestep", margin = 0.5 }
[[robots]]
id = "c"
start = [5.0, 1.0]
[[targets]]
id = "t"
start = [20.0, 20.0]
"""
    scenario = swarm.load(text)
    a, b, c = scenario.robots
    assert (a.planner, a.planner_params.margin) == ("examples.my_planner:Sidestep", 0.2)  # its own defaults
    assert (b.planner, b.planner_params.margin) == ("examples.my_planner:Sidestep", 0.5)
    assert (c.planner, c.planner_params.pop_size) == ("soma", 30)
    swarm.run(scenario).assert_caught().assert_no_collision()


def test_an_installed_packages_planner_is_found_by_its_entry_point(tmp_path, monkeypatch):
    """A package declaring ``[project.entry-points."swarm.planners"] straight-ep = "ep_planner:Straight"``: its
    name works as any planner's (an installed distribution is a .dist-info folder on the path)."""
    import swarm.planning.planners.base as registry

    monkeypatch.setattr(registry, "_REGISTRY", dict(registry._REGISTRY))
    (tmp_path / "ep_planner.py").write_text(
        "import numpy as np\nimport swarm\n\n\nclass Straight(swarm.Planner):\n"
        "    def plan(self, observation):\n        here = observation.position\n"
        "        if observation.target is None:\n            return swarm.Plan(waypoint=here.copy())\n"
        "        offset = observation.target - here\n"
        "        return swarm.Plan(waypoint=here + offset * min(1.0, self.body.moving_step / np.hypot(*offset)))\n"
    )
    info = tmp_path / "ep_planner-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: ep-planner\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[swarm.planners]\nstraight-ep = ep_planner:Straight\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "straight-ep" in registry.planner_names()
    result = swarm.run(PAPER, planner="straight-ep", max_ticks=30)
    assert result.ticks == 30 and {r.planner for r in swarm.load(PAPER, planner="straight-ep").robots} == {
        "straight-ep"
    }
