"""The docs say what is true now: checked here, fast, without a network.

Conventions (for whoever edits README.md and docs/*.md):

* **Paths.** Every repository path the docs cite — a token starting with ``swarm/``, ``scenarios/``,
  ``examples/``, ``docs/``, ``tests/`` or ``.ci/`` inside a backtick span or a fenced block, or a relative link
  target (from the top of the repository, or from the document's folder as GitHub reads it: an image beside a
  page) — must exist (a file or a directory). Under ``swarm/`` only ``….py`` and ``…/`` are paths: the rest are
  Zenoh keys (``swarm/run-1/cmd/r0``), as are ``swarm/<run>/…`` and globs. Cite
  a package (``swarm/core/``) or a function rather than a file that may move; history belongs in CHANGELOG.md.
* **Runnable blocks.** A fenced shell block preceded by the line ``<!-- test -->`` is run here as pasted, with
  bash (``set -euo pipefail``; a ``python`` block: fed to this venv's ``python``), in a fresh temporary
  directory that links to the repository's top-level entries,
  with this interpreter's ``bin`` first on PATH (so ``swarm`` and ``python`` are this venv's); it must exit 0
  within ``BLOCK_TIMEOUT`` seconds. Mark only blocks that are fast and self-contained: no display, no network
  beyond loopback. A block that listens on a fixed loopback port (``tcp/127.0.0.1:7447``) is skipped while
  something else holds that port.
* **Size.** README.md has at most ``README_MAX_LINES`` lines, and no table row in README.md or docs/*.md is
  longer than ``TABLE_ROW_MAX`` characters (the field tables generated into docs/protocol.md between
  ``<!-- fields:… -->`` and ``<!-- /fields -->`` are exempt: they are written by ``python -m swarm.protocol.docs``).
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
README_MAX_LINES = 220
TABLE_ROW_MAX = 200
BLOCK_TIMEOUT = 120
MARKER = "<!-- test -->"

PREFIXES = ("swarm/", "scenarios/", "examples/", "docs/", "tests/", ".ci/")
PATH = re.compile(r"^(?:swarm|scenarios|examples|docs|tests|\.ci)/[A-Za-z0-9_.\-/]*$")
FENCE = re.compile(r"^(\s*)(```+|~~~+)(.*)$")
SPAN = re.compile(r"`([^`\n]+)`")
LINK = re.compile(r"\]\(([^)\s]+)\)")
LOOPBACK_PORT = re.compile(r"tcp/127\.0\.0\.1:(\d+)")
SHELLS = {"bash", "sh", "shell", "console"}


def _name(doc: Path) -> str:
    return str(doc.relative_to(ROOT))


def blocks(text: str) -> list[tuple[int, str, str, bool]]:
    """Fenced blocks: (first line number, info string, body, marked runnable)."""
    found = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        opening = FENCE.match(lines[i])
        if not opening:
            i += 1
            continue
        fence, info = opening.group(2), opening.group(3).strip()
        before = next((line.strip() for line in reversed(lines[:i]) if line.strip()), "")
        body, j = [], i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            body.append(lines[j])
            j += 1
        found.append((i + 1, info, "\n".join(body) + "\n", before == MARKER))
        i = j + 1
    return found


def prose(text: str) -> str:
    """The text outside fenced blocks."""
    kept, inside, fence = [], False, ""
    for line in text.splitlines():
        opening = FENCE.match(line)
        if not inside and opening:
            inside, fence = True, opening.group(2)
        elif inside and line.strip().startswith(fence):
            inside = False
        elif not inside:
            kept.append(line)
    return "\n".join(kept)


def _candidates(chunk: str) -> set[str]:
    found = set()
    for token in re.split(r"[\s=,;()\[\]\"']+", chunk):
        token = token.split("::")[0].rstrip(".:")
        key = token.startswith("swarm/") and not token.endswith((".py", "/"))  # swarm/run-1/cmd/r0: a Zenoh key
        if token.startswith(PREFIXES) and PATH.match(token) and not key:
            found.add(token)
    return found


def cited_paths(text: str) -> set[str]:
    found = set()
    for span in SPAN.findall(prose(text)):
        found |= _candidates(span)
    for _, _, body, _ in blocks(text):
        found |= _candidates(body)
    for target in LINK.findall(text):
        if "://" not in target and not target.startswith("#"):
            found.add(target.split("#")[0])
    return found


def runnable() -> list[tuple[str, str]]:
    cases = []
    for doc in DOCS:
        for line, info, body, marked in blocks(doc.read_text(encoding="utf-8")):
            if marked:
                shell = info.split()[0] if info else ""
                if shell == "python":  # run as pasted into this venv's python
                    body = f"python - <<'PYTHON_BLOCK'\n{body}PYTHON_BLOCK\n"
                else:
                    assert shell in SHELLS, f"{_name(doc)}:{line}: a block marked {MARKER!r} is not shell or python"
                cases.append((f"{_name(doc)}:{line}", body))
    return cases


@pytest.mark.parametrize("doc", DOCS, ids=_name)
def test_cited_paths_exist(doc: Path):
    cited = cited_paths(doc.read_text(encoding="utf-8"))
    # a path from the top of the repository, or (a link, an image) from the document's folder, as GitHub reads it
    missing = sorted(p for p in cited if not (ROOT / p).exists() and not (doc.parent / p).exists())
    assert not missing, f"{_name(doc)} cites paths that do not exist: {missing}"


def test_the_path_finder_finds_paths_and_skips_keys():
    text = "See `swarm/core/` and `swarm run scenarios/paper.toml`; keys `swarm/<run>/cmd/<robot>`, `swarm/*/cmd/a`.\n"
    text += "```bash\npython -m pytest tests/integration/test_docs.py::test_x\n```\n[doc](docs/method.md#one-tick)\n"
    assert cited_paths(text) == {
        "swarm/core/",
        "scenarios/paper.toml",
        "tests/integration/test_docs.py",
        "docs/method.md",
    }


def test_readme_is_short():
    lines = (ROOT / "README.md").read_text(encoding="utf-8").splitlines()
    assert len(lines) <= README_MAX_LINES, f"README.md has {len(lines)} lines (at most {README_MAX_LINES})"


@pytest.mark.parametrize("doc", DOCS, ids=_name)
def test_table_rows_are_short(doc: Path):
    long, generated = [], False
    for number, line in enumerate(doc.read_text(encoding="utf-8").splitlines(), 1):
        if line.startswith("<!-- fields:"):
            generated = True
        elif line.startswith("<!-- /fields"):
            generated = False
        elif line.startswith("|") and len(line) > TABLE_ROW_MAX and not generated:
            long.append(f"{number} ({len(line)} characters)")
    assert not long, f"{_name(doc)}: table rows longer than {TABLE_ROW_MAX} characters at lines {', '.join(long)}"


def test_some_blocks_are_marked_runnable():
    assert runnable(), f"no block is marked {MARKER!r}: the docs' commands go unchecked"


@pytest.mark.parametrize(("where", "script"), runnable(), ids=[where for where, _ in runnable()])
def test_marked_block_runs(where: str, script: str):
    for port in sorted(set(LOOPBACK_PORT.findall(script))):
        with socket.socket() as probe:
            if probe.connect_ex(("127.0.0.1", int(port))) == 0:
                pytest.skip(f"{where}: something else listens on 127.0.0.1:{port}")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["RERUN_TELEMETRY"] = "0"  # whatever the docs' commands run, send nothing anywhere
    with tempfile.TemporaryDirectory(prefix="swarm-docs-") as workdir:
        for entry in ROOT.iterdir():
            if entry.name not in {".git", ".venv", ".venv-ci", "reports"}:
                os.symlink(entry, Path(workdir) / entry.name)
        # its own session, so that a block that hangs is stopped with every process it started
        process = subprocess.Popen(
            ["bash", "-c", "set -euo pipefail\n" + script],
            cwd=workdir,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            stdout, stderr = process.communicate(timeout=BLOCK_TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            stdout, stderr = process.communicate()
            pytest.fail(f"{where}: the block did not end within {BLOCK_TIMEOUT} s\n{stdout}\n{stderr}")
    assert process.returncode == 0, f"{where}: exit {process.returncode}\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
