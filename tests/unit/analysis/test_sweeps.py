"""Sweep files: what a grid and a zip expand to, what each parameter changes, one-line errors naming the file and
the key, and runs that are pure functions of (config, seed)."""

import pickle
from pathlib import Path

import pytest

from swarm.analysis.sweeps import SweepError, load_sweep, run_config, scenario_of
from tests.support.procs import ROOT

PAPER = ROOT / "scenarios" / "paper.toml"
THREE = ROOT / "tests" / "scenarios" / "three.toml"


def sweep_file(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_a_grid_is_every_combination_and_a_zip_varies_together(tmp_path):
    sweep = load_sweep(
        sweep_file(
            tmp_path,
            f"""
seeds = {{ first = 5, count = 3 }}
[grid]
scenario = ["{PAPER}", "{THREE}"]
moving_step = [0.4, 0.5]
[zip]
robots = [1, 2, 3]
max_ticks = [50, 60, 70]
""",
        )
    )
    assert len(sweep.configs) == 2 * 2 * 3 and sweep.seeds == (5, 6, 7) and len(sweep.runs()) == 36
    assert sweep.columns[:6] == ("config_hash", "scenario", "moving_step", "robots", "max_ticks", "seed")
    combos = {tuple(dict(c.parameters)[k] for k in ("moving_step", "robots", "max_ticks")) for c in sweep.configs}
    assert combos == {(m, r, t) for m in (0.4, 0.5) for r, t in ((1, 50), (2, 60), (3, 70))}
    assert len({c.hash for c in sweep.configs}) == 12
    scenario = scenario_of(sweep.configs[-1])
    assert len(scenario.robots) == 3 and scenario.max_ticks == 70 and {r.moving_step for r in scenario.robots} == {0.5}


def test_the_hash_depends_on_the_scenario_text_and_the_parameters_not_on_the_folder(tmp_path):
    text = 'seeds = [0]\n[grid]\nscenario = ["paper.toml"]\nmoving_step = [0.4]\n'
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    for folder in ("a", "b"):
        (tmp_path / folder / "paper.toml").write_text(PAPER.read_text())
    a, b = (load_sweep(sweep_file(tmp_path / f, text)).configs[0] for f in ("a", "b"))
    assert a.hash == b.hash and a.scenario_file != b.scenario_file
    (tmp_path / "b" / "paper.toml").write_text(PAPER.read_text().replace("max_ticks = 400", "max_ticks = 401"))
    assert load_sweep(sweep_file(tmp_path / "b", text)).configs[0].hash != a.hash


def test_a_dotted_key_changes_the_scenario_file_and_toml_nesting_is_the_same_axis(tmp_path):
    quoted = load_sweep(
        sweep_file(
            tmp_path,
            f'seeds = [0]\n[grid]\nscenario = ["{PAPER}"]\n"robot_defaults.sensor_range" = [5.0]\n'
            '"obstacles.0.radius" = [1.5]\n',
        )
    )
    nested = load_sweep(
        sweep_file(
            tmp_path,
            f'seeds = [0]\n[grid]\nscenario = ["{PAPER}"]\nrobot_defaults.sensor_range = [5.0]\n'
            "obstacles.0.radius = [1.5]\n",
            "nested.toml",
        )
    )
    assert quoted.configs[0].hash == nested.configs[0].hash
    scenario = scenario_of(nested.configs[0])
    assert scenario.robots[0].sensor_range == 5.0 and scenario.obstacles[0].radius == 1.5


def test_planner_parameters_apply_to_the_planners_that_have_them(tmp_path):
    sweep = load_sweep(
        sweep_file(
            tmp_path,
            f'seeds = [0]\n[grid]\nscenario = ["{PAPER}"]\nplanner = ["soma", "orca"]\n"planner.pop_size" = [12]\n',
        )
    )
    soma, orca = (scenario_of(c).robots[0] for c in sweep.configs)
    assert soma.planner == "soma" and soma.planner_params.pop_size == 12 and soma.planner_params.migrations == 10
    assert orca.planner == "orca" and not hasattr(orca.planner_params, "pop_size")


def test_a_run_is_a_pure_picklable_function_of_config_and_seed(tmp_path):
    sweep = load_sweep(sweep_file(tmp_path, f'seeds = [0, 1]\n[grid]\nscenario = ["{THREE}"]\nmoving_step = [0.6]\n'))
    config = sweep.configs[0]
    clone = pickle.loads(pickle.dumps(config))
    assert clone == config
    first = run_config(config, 1)
    scenario_of.cache_clear()
    assert run_config(clone, 1) == first
    assert first["seed"] == 1 and first["config_hash"] == config.hash and first["moving_step"] == 0.6
    assert list(first) == list(sweep.columns)
    assert first["caught"] is True and first["collisions"] == 0 and isinstance(first["steps"], int)


BAD = [
    ("seeds = [0\n", "invalid TOML"),
    ('seed = [0]\n[grid]\nscenario = ["{paper}"]\n', "seed: unknown key; did you mean 'seeds'?"),
    ('[grid]\nscenario = ["{paper}"]\n', "seeds: missing"),
    ('seeds = "all"\n[grid]\nscenario = ["{paper}"]\n', "seeds: expected a non-empty array"),
    ('seeds = [0, 0]\n[grid]\nscenario = ["{paper}"]\n', "seeds: a seed given twice"),
    ('seeds = {{ first = 0 }}\n[grid]\nscenario = ["{paper}"]\n', "seeds.count: missing"),
    ("seeds = [0]\n[grid]\nmoving_step = [0.4]\n", "grid.scenario: missing"),
    ('seeds = [0]\n[grid]\nscenario = ["nope.toml"]\n', "grid.scenario 'nope.toml': no such file"),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\nmoving_step = 0.4\n',
        "grid.moving_step: expected a non-empty array",
    ),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\nmoving_step = []\n', "grid.moving_step: expected a non-empty array"),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\nmoving_step = [-0.4]\n', "grid.moving_step: expected moving steps"),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\nrobots = [0]\n', "grid.robots: expected robot counts"),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\nplanner = ["somma"]\n', "grid.planner: "),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\nseed = [1, 2]\n', "grid.seed: a column of every row"),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\nmax_ticks = [10, "x"]\n', "grid.max_ticks: values of different"),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\n"robots.0.start" = [[1, 1]]\n', "grid.robots.0.start: each value"),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\n[zip]\nmax_ticks = [10, 20]\nrobots = [1]\n',
        "zip: arrays of different lengths: max_ticks 2, robots 1",
    ),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\nrobots = [1]\n[zip]\nrobots = [2]\n',
        "zip.robots: also in [grid]",
    ),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\n"robot_defaults.sensr_range" = [3.0]\n',
        "grid.robot_defaults.sensr_range = 3.0 (scenario {paper}): robot_defaults.sensr_range: unknown key; did "
        "you mean 'sensor_range'?",
    ),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\n"robot_default.radius" = [1.0]\n',
        "grid.robot_default.radius = 1.0 (scenario {paper}): robot_default: no such table in the scenario file",
    ),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\n"obstacles.12.radius" = [1.0]\n',
        "obstacles.12: an array of 9: expected an index 0..8, got '12'",
    ),
    (
        'seeds = [0]\n[grid]\nscenario = ["{paper}"]\n"planner.pop_sise" = [10]\n',
        "grid.planner.pop_sise: no planner of this sweep has it (unknown key; did you mean 'pop_size'?)",
    ),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\n"planner.pop_size" = [1]\n', "planner.pop_size: must be >= 2"),
    ('seeds = [0]\n[grid]\nscenario = ["{paper}"]\ndt = [-1.0]\n', "grid.dt = -1.0 (scenario {paper}): dt:"),
]


@pytest.mark.parametrize(("text", "expected"), BAD, ids=[e.split(":")[0][:40] for _, e in BAD])
def test_a_bad_sweep_file_is_one_line_naming_the_file_the_key_and_the_problem(tmp_path, text, expected):
    path = sweep_file(tmp_path, text.format(paper=PAPER))
    with pytest.raises(SweepError) as caught:
        load_sweep(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(f"{path}: "), message
    assert expected.format(paper=PAPER) in message, message


def test_a_missing_or_unreadable_sweep_file_is_one_line(tmp_path):
    with pytest.raises(SweepError, match="no such file"):
        load_sweep(tmp_path / "none.toml")
    with pytest.raises(SweepError, match="is a directory"):
        load_sweep(tmp_path)
