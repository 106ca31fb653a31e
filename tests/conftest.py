"""Suite-wide set-up. Tests under tests/integration start processes (worlds, agents, the swarm command) and are
marked ``processes``: ``pytest -m "not processes"`` runs the pure ones alone, in well under a minute."""

from pathlib import Path

import pytest

from tests.support.procs import ROOT, SCENARIOS

INTEGRATION = ROOT / "tests" / "integration"


def pytest_addoption(parser, pluginmanager):
    """pyproject's ``timeout`` is pytest-timeout's (the test extra installs it); without the plugin, a run of plain
    ``pytest`` knows the key all the same instead of warning of an unknown option (the limit then does not apply)."""
    if not pluginmanager.has_plugin("timeout"):
        parser.addini("timeout", "per-test time limit in seconds (pytest-timeout is not installed: not enforced)")


def pytest_sessionstart(session):
    """Compile the SOMA kernel once, before any test starts agent processes: on a fresh clone each of them would
    otherwise compile it at the same time (3-4 s of CPU each) instead of loading it from the on-disk cache."""
    from swarm.planning.planners.soma import warm_up

    warm_up()


def pytest_collection_modifyitems(config, items):
    for item in items:
        if INTEGRATION in Path(str(item.path)).parents:
            item.add_marker(pytest.mark.processes)


@pytest.fixture
def paper_path() -> Path:
    return SCENARIOS / "paper.toml"
