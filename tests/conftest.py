import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / "scenarios"


@pytest.fixture
def paper_path() -> Path:
    return SCENARIOS / "paper.toml"


def swarm_command() -> list[str]:
    """The CLI as a subprocess, independent of PATH."""
    return [sys.executable, "-m", "swarm.cli"]
