"""Golden trajectories: every shipped scenario × planner, seeded, reduced to a SHA-256 of its exact float64 path.

The refactors and optimisations of the core must keep these bit for bit (a change on purpose rewrites the file in
a commit that says so):

    python -m tests.support.golden_trajectories --write
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "tests" / "golden" / "trajectories.json"
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.toml")) + [ROOT / "tests" / "scenarios" / "three.toml"]
PLANNERS = ("soma", "orca", "potential", "greedy")


def cases() -> list[tuple[str, str, int | None, float | None]]:
    """(scenario file relative to the repository, planner, seed or None for the scenario's, moving step override)."""
    out = []
    for path in SCENARIO_FILES:
        relative = str(path.relative_to(ROOT))
        out += [(relative, planner, None, None) for planner in PLANNERS]
        out.append((relative, "soma", 7, None))  # a second seed of the default planner
    out.append(("scenarios/paper.toml", "soma", 5, 0.4))  # the paper's Monte-Carlo setting
    return out


def case_id(scenario: str, planner: str, seed: int | None, moving_step: float | None) -> str:
    return f"{Path(scenario).stem}/{planner}/seed={'default' if seed is None else seed}" + (
        "" if moving_step is None else f"/step={moving_step:g}"
    )


def digest(trajectories: dict[str, np.ndarray]) -> str:
    """SHA-256 over the robots' paths in id order, as little-endian float64."""
    h = hashlib.sha256()
    for robot in sorted(trajectories):
        h.update(robot.encode() + b"\0")
        h.update(np.ascontiguousarray(trajectories[robot], dtype="<f8").tobytes())
    return h.hexdigest()


def compute(scenario: str, planner: str, seed: int | None, moving_step: float | None) -> dict:
    from swarm.core.episode import run_episode
    from swarm.core.scenario import load_scenario

    loaded = load_scenario(ROOT / scenario).with_planner(planner).with_overrides(moving_step=moving_step)
    result = run_episode(loaded, seed=seed, keep_trajectories=True)
    return {"ticks": result.ticks, "outcome": result.outcome, "sha256": digest(result.trajectories)}


def load() -> dict[str, dict]:
    return json.loads(GOLDEN.read_text(encoding="utf-8"))


def write(only_new: bool) -> None:
    """Every case anew, or (``only_new``) only the cases the file lacks, after checking that every case it has
    still gives its recorded trajectories: a new scenario must not move an old one."""
    golden = load() if only_new else {}
    for case in cases():
        key = case_id(*case)
        result = compute(*case)
        if key in golden and golden[key] != result:
            sys.exit(f"{key}: differs from the golden file; nothing written")
        golden[key] = result
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(golden, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{GOLDEN}: {len(golden)} cases")


if __name__ == "__main__":
    if sys.argv[1:] not in (["--write"], ["--add"]):
        sys.exit("usage: python -m tests.support.golden_trajectories --write | --add (only the cases the file lacks)")
    write(only_new=sys.argv[1] == "--add")
