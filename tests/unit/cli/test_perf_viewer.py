"""``swarm perf viewer``: its one-line refusals without Playwright, a Chromium or the recording (the measurement
itself needs a browser: docs/performance.md; the messages it reads and writes: tests/unit/analysis)."""

import builtins

import pytest

from swarm.cli.app import main


def test_without_playwright_it_says_so_in_one_line_and_exits_non_zero(monkeypatch, capsys, tmp_path):
    real_import = builtins.__import__

    def no_playwright(name, *args, **kwargs):
        if name.startswith("playwright"):
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_playwright)
    code = main(["perf", "viewer", str(tmp_path / "x.rrd")])
    err = capsys.readouterr().err.strip()
    assert code != 0 and len(err.splitlines()) == 1 and "Playwright" in err and "viewer" in err, err


def test_without_chromium_it_says_so_in_one_line_and_exits_non_zero(capsys, tmp_path):
    pytest.importorskip("playwright")
    code = main(["perf", "viewer", str(tmp_path / "x.rrd"), "--chromium", str(tmp_path / "no-chromium")])
    err = capsys.readouterr().err.strip()
    assert code != 0 and len(err.splitlines()) == 1 and "Chromium" in err, err


def test_a_missing_recording_is_a_usage_error(capsys, tmp_path):
    pytest.importorskip("playwright")
    fake = tmp_path / "chromium"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    code = main(["perf", "viewer", str(tmp_path / "none.rrd"), "--chromium", str(fake)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "no such recording" in err and len(err.splitlines()) == 1, err
