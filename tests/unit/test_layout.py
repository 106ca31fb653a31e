"""The architecture, written down once and checked: which package may import which, and what gets installed.

Layers, top to bottom; a module may import its own package and the layers below it, never one above. Packages
separated in one layer are independent of each other. No import cycles either, lazy imports (inside functions)
included: a cycle hidden by a lazy import is still two modules that cannot be understood apart.
"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

LAYERS: list[tuple[str, ...]] = [
    ("swarm.cli", "swarm.testing"),  # the command line and the pytest plugin: compose everything below
    ("swarm.runs",),  # the Python front door (swarm.load / run / bench), which `import swarm` re-exports
    ("swarm.pettingzoo",),  # PettingZoo's conventional name for the parallel environment
    ("swarm.world", "swarm.agents", "swarm.analysis", "swarm.rl"),  # process shells; benches, perf; learning
    ("swarm.process", "swarm.recording"),  # child processes and the Zenoh transport; what a recording shows
    ("swarm.session",),  # the rules of a run (joining, commands, deadlines, report) for any transport
    ("swarm.protocol", "swarm.ros2"),  # the wire messages and keys; ROS 2's (rmw_zenoh's) layout
    ("swarm.core",),  # world physics, scenarios, motions, expressions, in-process episodes
    ("swarm.planning",),  # how a robot plans (fitness, SOMA, tracking, planners)
    ("swarm.contracts", "swarm.result"),  # what a robot senses and answers; what a run gave
    ("swarm.geometry",),  # distances to shapes, shared by the world and the planners
    (
        "swarm.config",
        "swarm.defaults",
        "swarm.log",
    ),  # typed configuration tables; every default and exit code; log lines
    ("swarm.ids",),  # the one rule for ids, and the map's ids
]
PURE = (
    "swarm.ids",
    "swarm.contracts",
    "swarm.config",
    "swarm.defaults",
    "swarm.geometry",
    "swarm.planning",
    "swarm.core",
    "swarm.protocol",
    "swarm.session",
)
# third-party packages that only some layers may load (the rest: numpy, msgspec, pyrvo, ... are free)
ONLY_IN = {
    "zenoh": ("swarm.process", "swarm.world", "swarm.agents"),
    "rerun": ("swarm.recording",),
    "gymnasium": ("swarm.rl",),
    "pettingzoo": ("swarm.rl", "swarm.pettingzoo"),
    # the sweeps' rows files and charts, and the clusters they may run on (extras): the analysis layer only
    "pyarrow": ("swarm.analysis",),
    "matplotlib": ("swarm.analysis",),
    "ray": ("swarm.analysis",),
    "dask": ("swarm.analysis",),
    "distributed": ("swarm.analysis",),
    "tqdm": ("swarm.cli",),  # the progress bar (an extra)
    "playwright": ("swarm.cli",),  # swarm perf viewer's headless browser (the viewer extra)
    "imageio": ("swarm.recording",),  # GIF and MP4 files of a run (the media extra)
    "imageio_ffmpeg": ("swarm.recording",),
    "cryptography": ("swarm.process",),  # the run's TLS certificates (the tls extra)
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def sources() -> list[Path]:
    return sorted((ROOT / "swarm").rglob("*.py"))


def imports_of(path: Path) -> list[tuple[int, str]]:
    """Every module an import statement names (lazy ones inside functions included), with its line."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            assert node.level == 0, f"{path}:{node.lineno}: relative import (write it absolute)"
            found += [(node.lineno, node.module)] + [(node.lineno, f"{node.module}.{a.name}") for a in node.names]
    return found


def layer_of(module: str) -> int | None:
    for index, layer in enumerate(LAYERS):
        if any(module == package or module.startswith(package + ".") for package in layer):
            return index
    return None


def package_of(module: str) -> str | None:
    for layer in LAYERS:
        for package in layer:
            if module == package or module.startswith(package + "."):
                return package
    return None


def test_every_module_belongs_to_a_layer():
    unplaced = [module_name(p) for p in sources() if layer_of(module_name(p)) is None and module_name(p) != "swarm"]
    assert not unplaced, f"modules outside every layer: {unplaced}"


@pytest.mark.parametrize("path", sources(), ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_respect_the_layers(path):
    me = module_name(path)
    mine, my_package = layer_of(me), package_of(me)
    for line, imported in imports_of(path):
        top = imported.split(".")[0]
        where = f"{path.relative_to(ROOT)}:{line} imports {imported}"
        assert not top.startswith("rerun_"), f"{where}: rerun's private modules are not used (the public SDK only)"
        if top in ONLY_IN:
            allowed = ONLY_IN[top]
            assert any(me == p or me.startswith(p + ".") for p in allowed), f"{where}: only {allowed} may"
            assert not any(me == p or me.startswith(p + ".") for p in PURE), f"{where} (a pure package)"
        if top != "swarm" or imported == "swarm" or mine is None:
            continue
        theirs, their_package = layer_of(imported), package_of(imported)
        if theirs is None or their_package == my_package:
            continue
        assert theirs > mine, f"{where}: {their_package} is not below {my_package}"


def test_only_the_swarm_package_is_installed_and_the_tree_is_the_package():
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"]["setuptools"]
    assert setuptools == {"packages": {"find": {"include": ["swarm", "swarm.*"]}}}  # no remapped folders
    assert not (ROOT / "world").exists() and not (ROOT / "agents").exists()
    folders = {p.parent for p in sources()}
    assert all((folder / "__init__.py").exists() for folder in folders), "a folder of modules without __init__.py"


def import_graph() -> dict[str, set[str]]:
    """Module -> the project's modules it imports (a name imported from a package that is a module of its own counts
    as that module)."""
    modules = {module_name(p): p for p in sources()}
    graph: dict[str, set[str]] = {}
    for me, path in modules.items():
        edges = set()
        for _, imported in imports_of(path):
            while imported not in modules and "." in imported:
                imported = imported.rsplit(".", 1)[0]
            if imported in modules and imported != me:
                edges.add(imported)
        graph[me] = edges
    # `from swarm.x import y` names both swarm.x and swarm.x.y: where y is a module, the import is of y alone
    for me, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.ImportFrom)
                and node.module in modules
                and all(f"{node.module}.{a.name}" in modules for a in node.names)
            ):
                graph[me].discard(node.module)
                graph[me] |= {f"{node.module}.{a.name}" for a in node.names} - {me}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_import_cycles_lazy_imports_included():
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_the_command_line_is_a_package_of_small_modules_with_one_main():
    cli = ROOT / "swarm" / "cli"
    assert (cli / "__init__.py").exists() and (cli / "__main__.py").exists()  # python -m swarm.cli
    assert not (ROOT / "swarm" / "cli.py").exists()
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"]
    assert scripts == {"swarm": "swarm.cli:main"}
    long = {p.name: n for p in cli.glob("*.py") if (n := len(p.read_text(encoding="utf-8").splitlines())) > 300}
    assert not long, f"modules of swarm/cli over 300 lines (one verb, or one group of verbs, each): {long}"


def test_the_tests_are_laid_out_like_the_package():
    """Pure tests in tests/unit (by package: tests/unit/<package>/ for swarm/<package>/), tests that start processes
    in tests/integration (marked ``processes`` by the conftest), helpers in tests/support; no test elsewhere."""
    tests = ROOT / "tests"
    stray = [p.relative_to(ROOT) for p in tests.rglob("test_*.py") if p.parent.name not in ("unit", "integration")]
    stray = [p for p in stray if p.parts[1:2] != ("unit",)]
    assert stray == [], f"test files outside tests/unit and tests/integration: {stray}"
    packages = {p.name for p in (ROOT / "swarm").iterdir() if (p / "__init__.py").exists()}
    folders = {p.name for p in (tests / "unit").iterdir() if p.is_dir() and p.name != "__pycache__"}
    assert folders <= packages, f"tests/unit folders that are no package of swarm/: {sorted(folders - packages)}"
    assert not list((tests / "support").glob("test_*.py"))


def test_every_module_has_a_name_of_its_own():
    """No two modules share a file name (a package's __init__ aside): a name found in a traceback, a profile or a
    grep says which module it is."""
    names: dict[str, list[str]] = {}
    for path in sources():
        if path.name != "__init__.py":
            names.setdefault(path.name, []).append(str(path.relative_to(ROOT)))
    assert {name: paths for name, paths in names.items() if len(paths) > 1} == {}
