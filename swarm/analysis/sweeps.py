"""Sweep files (``swarm sweep``): scenario files × parameters × seeds, expanded into runs, each run a pure function
of (config, seed) that gives one row. The reference of the format is docs/sweeps.md.

Every error is a :class:`SweepError` whose message is one line: ``FILE: key: what is wrong``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import itertools
import json
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarm.analysis.bench import episode_record
from swarm.config import ConfigError, build, check_keys, read_text, to_table
from swarm.core.episode import run_episode
from swarm.core.overrides import apply_overrides
from swarm.core.scenario import Scenario, ScenarioError, load_scenario, scenario_from_table
from swarm.planning.planners import PlannerNotFound, planner_class

__all__ = ["METRICS", "Sweep", "SweepConfig", "SweepError", "load_sweep", "run_config", "sweep_from_table"]

SWEEP_KEYS = ("description", "seeds", "grid", "zip")
# parameters that change a scenario as the command line's flags do (swarm.core.overrides); ``planner.KEY`` is a
# parameter of every robot's planner; any other name is a key of the scenario file by its dotted path
RUN_PARAMETERS = ("scenario", "robots", "planner", "moving_step")
# what a run measures, one column each (a bench's per-run record, swarm.analysis.bench.episode_record, without
# the per-robot records; timings are left out so that a row depends on (config, seed) alone)
METRICS = (
    "caught",
    "outcome",
    "steps",
    "collisions",
    "collisions_obstacle",
    "collisions_robot",
    "min_clearance",
    "path_length",
    "discomfort_ticks",
    "robot_steps",
    "detected",
)
RESERVED = ("config_hash", "seed", *METRICS)
_TYPE_NAMES = {bool: "boolean", int: "number", float: "number", str: "string"}


class SweepError(ValueError):
    """A sweep file that cannot be used; ``str()`` is the one line to show the user."""


@dataclass(frozen=True)
class SweepConfig:
    """One combination of a sweep's parameters: all a run needs besides its seed (picklable and hashable, so that
    it can travel to a worker process or another machine). The scenario travels as its text."""

    scenario_text: str
    scenario_file: str  # absolute: names the scenario in errors; its folder is where the scenario's map file is
    parameters: tuple[tuple[str, Any], ...]  # (name, value) in the rows' column order, ``scenario`` first
    hash: str  # of the scenario's text and the parameters: the key, with the seed, of a row already written


@dataclass(frozen=True)
class Sweep:
    source: str
    description: str
    configs: tuple[SweepConfig, ...]
    seeds: tuple[int, ...]
    columns: tuple[str, ...]  # the rows' columns, in order

    def runs(self) -> list[tuple[SweepConfig, int]]:
        """Every (config, seed), configs in the grid's order, each with every seed."""
        return [(config, seed) for config in self.configs for seed in self.seeds]


def run_config(config: SweepConfig, seed: int) -> dict[str, Any]:
    """One run of a sweep as its row: the config's hash, its parameters, the seed, what the run measured. The same
    (config, seed) gives the same row in any process of any machine with this code (and the scenario's map)."""
    record = episode_record(run_episode(scenario_of(config), seed))
    metrics = {name: record[name] for name in METRICS} | {"detected": ",".join(record["detected"])}
    return {"config_hash": config.hash, **dict(config.parameters), "seed": seed, **metrics}


@functools.lru_cache(maxsize=16)  # a worker runs a config's seeds one after another: parse its scenario once
def scenario_of(config: SweepConfig) -> Scenario:
    """The config's scenario: its file's keys changed (by dotted path), then its planner, robot count, moving step
    and planner parameters, in the command line's order (swarm.core.overrides)."""
    table = tomllib.loads(config.scenario_text)
    given = dict(config.parameters)
    for name, value in config.parameters:
        if name not in RUN_PARAMETERS and not name.startswith("planner."):
            _set_key(table, name, value)
    scenario = scenario_from_table(table, config.scenario_file)
    scenario = apply_overrides(
        scenario, planner=given.get("planner"), robots=given.get("robots"), moving_step=given.get("moving_step")
    )
    for name, value in config.parameters:
        if name.startswith("planner."):
            scenario = _with_planner_parameter(scenario, name.removeprefix("planner."), value)
    return scenario


def _set_key(table: dict[str, Any], dotted: str, value: Any) -> None:
    """Set ``a.b.0.c`` in a TOML table: tables by key, arrays by index; the last key may be new (the scenario's
    own validation then says whether it is one)."""
    *parents, last = dotted.split(".")
    node: Any = table
    for depth, key in enumerate(parents):
        node = _child(node, key, ".".join(parents[: depth + 1]))
    if isinstance(node, list):
        index = _index(node, last, dotted)
        node[index] = value
    elif isinstance(node, dict):
        node[last] = value
    else:
        raise ConfigError(dotted, f"{'.'.join(parents)} is a {type(node).__name__}, not a table or an array")


def _child(node: Any, key: str, where: str) -> Any:
    if isinstance(node, list):
        return node[_index(node, key, where)]
    if isinstance(node, dict):
        if key not in node:
            raise ConfigError(where, "no such table in the scenario file")
        return node[key]
    raise ConfigError(where, f"a {type(node).__name__} has no keys")


def _index(array: list, key: str, where: str) -> int:
    if not key.isdigit() or int(key) >= len(array):
        raise ConfigError(where, f"an array of {len(array)}: expected an index 0..{len(array) - 1}, got {key!r}")
    return int(key)


def _with_planner_parameter(scenario: Scenario, key: str, value: Any) -> Scenario:
    """Every robot whose planner has parameter ``key`` with it set to ``value`` (a planner without it, such as
    ORCA in a comparison with SOMA, keeps its own parameters)."""
    robots = []
    for robot in scenario.robots:
        fields = to_table(robot.planner_params)
        if key in fields:
            params = build(type(robot.planner_params), fields | {key: value}, "planner")
            robot = dataclasses.replace(robot, planner_params=params)
        robots.append(robot)
    return dataclasses.replace(scenario, robots=tuple(robots))


# ---------------------------------------------------------------------------------------------------------------
# the file


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file, and every config it makes. Raises :class:`SweepError` (one line)."""
    path = Path(path)
    text = read_text(path, "a sweep file", SweepError)
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SweepError(f"{path}: invalid TOML: {exc}") from None
    return sweep_from_table(table, str(path), path.parent)


def sweep_from_table(table: Mapping[str, Any], source: str, folder: Path) -> Sweep:
    """A sweep from its parsed table; ``folder``: where its relative scenario paths start."""
    try:
        return _sweep(table, source, folder)
    except ConfigError as exc:
        raise SweepError(f"{source}: {exc}") from None


def _sweep(table: Mapping[str, Any], source: str, folder: Path) -> Sweep:
    check_keys(table, SWEEP_KEYS, "")
    description = table.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("description", f"expected a string, got {description!r}"[:200])
    seeds = _seeds(table.get("seeds"))
    grid, zipped = _axes(table, "grid"), _axes(table, "zip")
    for name in set(grid) & set(zipped):
        raise ConfigError(f"zip.{name}", "also in [grid]: an axis is varied in one of them")
    lengths = {name: len(values) for name, values in zipped.items()}
    if len(set(lengths.values())) > 1:
        raise ConfigError("zip", "arrays of different lengths: " + ", ".join(f"{k} {n}" for k, n in lengths.items()))
    axes = {**grid, **zipped}
    if "scenario" not in axes:
        raise ConfigError("grid.scenario", "missing: name the scenario files in grid.scenario (or zip.scenario)")
    where = {name: f"grid.{name}" for name in grid} | {name: f"zip.{name}" for name in zipped}
    for name, values in axes.items():
        axes[name] = _checked_values(name, values, where[name], folder)
    files = {written: _scenario_file(written, folder, where["scenario"]) for written in axes["scenario"]}
    columns = ("scenario", *(name for name in axes if name != "scenario"))
    combinations = [
        dict(zip(grid, values)) | dict(zip(zipped, row))
        for values in itertools.product(*(axes[name] for name in grid))
        for row in (zip(*(axes[name] for name in zipped)) if zipped else [()])
    ]
    configs = tuple(_config(files, {name: c[name] for name in columns}, where) for c in combinations)
    _check_planner_parameters(configs, where)
    return Sweep(source, description, configs, seeds, ("config_hash", *columns, "seed", *METRICS))


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, Mapping):
        check_keys(value, ("first", "count"), "seeds")
        first, count = value.get("first", 0), value.get("count")
        if count is None:
            raise ConfigError("seeds.count", "missing: how many seeds, from seeds.first (default 0)")
        for key, number, least in (("first", first, 0), ("count", count, 1)):
            if isinstance(number, bool) or not isinstance(number, int) or number < least:
                raise ConfigError(f"seeds.{key}", f"expected a whole number >= {least}, got {number!r}"[:200])
        return tuple(range(first, first + count))
    if isinstance(value, list) and value:
        for i, seed in enumerate(value):
            if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
                raise ConfigError(f"seeds[{i}]", f"expected a whole number >= 0, got {seed!r}"[:200])
        if len(set(value)) < len(value):
            raise ConfigError("seeds", "a seed given twice")
        return tuple(value)
    if value is None:
        raise ConfigError("seeds", "missing: seeds = [0, 1, 2] or seeds = { first = 0, count = 20 }")
    raise ConfigError("seeds", f"expected a non-empty array of seeds or {{ first, count }}, got {value!r}"[:200])


def _axes(table: Mapping[str, Any], key: str) -> dict[str, list]:
    """The axes of [grid] or [zip], nested tables flattened: ``robot_defaults.sensor_range = [3, 4]`` (TOML's dotted
    key, a nested table) and ``"robot_defaults.sensor_range" = [3, 4]`` (a quoted key) are the same axis."""
    value = table.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigError(key, f"expected a table of parameters, each with an array of values, got {value!r}"[:200])
    found: dict[str, list] = {}

    def walk(node: Mapping[str, Any], prefix: str) -> None:
        for name, values in node.items():
            dotted = f"{prefix}{name}"
            if isinstance(values, Mapping):
                walk(values, f"{dotted}.")
            elif dotted in found:
                raise ConfigError(f"{key}.{dotted}", "given twice")
            else:
                found[dotted] = values

    walk(value, "")
    return found


def _checked_values(name: str, values: Any, where: str, folder: Path) -> list:
    if not isinstance(values, list) or not values:
        raise ConfigError(where, f"expected a non-empty array of values, got {values!r}"[:200])
    if name in RESERVED:
        hint = "; the seeds are the key `seeds`" if name == "seed" else ""
        raise ConfigError(where, f"a column of every row, not a parameter{hint}")
    kinds = {_TYPE_NAMES.get(type(v), "other") for v in values}
    if "other" in kinds:
        raise ConfigError(where, "each value is a string, a number or a boolean (no arrays or tables)")
    if len(kinds) > 1:
        raise ConfigError(where, f"values of different types ({', '.join(sorted(kinds))})")
    if any(type(v) is float for v in values) and kinds == {"number"}:
        values = [float(v) for v in values]  # one column type: 1 and 0.5 are both numbers of metres
    if len(set(values)) < len(values):
        raise ConfigError(where, "a value given twice")
    if name == "scenario" and kinds != {"string"}:
        raise ConfigError(where, "expected the paths of scenario files")
    if name == "planner":
        for value in values:
            try:
                planner_class(str(value))
            except PlannerNotFound as exc:
                raise ConfigError(where, str(exc)) from None
    if name == "robots" and any(isinstance(v, bool) or not isinstance(v, int) or v < 1 for v in values):
        raise ConfigError(where, f"expected robot counts (whole numbers >= 1), got {values!r}"[:200])
    if name == "moving_step" and any(isinstance(v, bool) or not isinstance(v, int | float) or v <= 0 for v in values):
        raise ConfigError(where, f"expected moving steps in metres (> 0), got {values!r}"[:200])
    if name == "moving_step":
        values = [float(v) for v in values]
    return values


def _scenario_file(written: str, folder: Path, where: str) -> tuple[str, str]:
    """(absolute path, text) of a scenario named in the sweep file (relative to its folder), checked to load."""
    path = (folder / written).resolve()
    try:
        load_scenario(path)
    except ScenarioError as exc:
        raise ConfigError(f"{where} {written!r}", _without_source(exc, path)) from None
    return str(path), path.read_text(encoding="utf-8")


def _without_source(exc: Exception, file: str | Path) -> str:
    """A scenario's error without its absolute path in front: the sweep's error names the scenario as written."""
    return str(exc).removeprefix(f"{file}: ")


def _config(files: dict[str, tuple[str, str]], parameters: dict[str, Any], where: dict[str, str]) -> SweepConfig:
    file, text = files[parameters["scenario"]]
    canonical = json.dumps({"scenario_text": text, "parameters": parameters}, sort_keys=True)
    config = SweepConfig(text, file, tuple(parameters.items()), hashlib.sha256(canonical.encode()).hexdigest()[:16])
    try:
        scenario_of(config)
    except (ConfigError, ScenarioError, PlannerNotFound) as exc:
        raise ConfigError(_culprit(files, parameters, where), _without_source(exc, file)) from None
    return config


def _culprit(files: dict[str, tuple[str, str]], parameters: dict[str, Any], where: dict[str, str]) -> str:
    """The axis (and value) of a config that cannot be built: the first parameter that fails with its scenario
    alone, else the whole combination."""
    for name, value in parameters.items():
        if name == "scenario":
            continue
        alone = {"scenario": parameters["scenario"], name: value}
        file, text = files[alone["scenario"]]
        try:
            scenario_of(SweepConfig(text, file, tuple(alone.items()), ""))
        except (ConfigError, ScenarioError, PlannerNotFound):
            return f"{where[name]} = {value!r} (scenario {parameters['scenario']})"
    return "the combination " + ", ".join(f"{k} = {v!r}" for k, v in parameters.items())


def _check_planner_parameters(configs: tuple[SweepConfig, ...], where: dict[str, str]) -> None:
    """A ``planner.KEY`` axis that no planner of the sweep has would change nothing: a misspelt key."""
    for name in (n for n in where if n.startswith("planner.")):
        key = name.removeprefix("planner.")
        known: set[str] = set()
        for config in configs:
            for robot in scenario_of(config).robots:
                known |= set(to_table(robot.planner_params))
        if key not in known:
            try:
                check_keys({key: None}, sorted(known), "planner")
            except ConfigError as exc:
                raise ConfigError(where[name], f"no planner of this sweep has it ({exc.message})") from None
