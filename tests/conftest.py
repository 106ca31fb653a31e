import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


def pytest_sessionstart(session):
    """Compile the SOMA kernel once, before any test starts agent processes: on a fresh clone each of them would
    otherwise compile it at the same time (3-4 s of CPU each) instead of loading it from the on-disk cache."""
    from swarm.planning.planners.soma import warm_up

    warm_up()


@pytest.fixture
def paper_path() -> Path:
    return SCENARIOS / "paper.toml"


def swarm_command() -> list[str]:
    """The CLI as a subprocess, independent of PATH."""
    return [sys.executable, "-m", "swarm.cli"]
