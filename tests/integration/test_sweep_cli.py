"""``swarm sweep`` and ``swarm plot`` from outside: a sweep stopped by Ctrl-C or killed mid-way resumes to the rows
of one uninterrupted sweep, progress on a pipe, the chart files, and one-line errors."""

import os
import signal
import subprocess
import sys
import time

import pytest

from swarm.analysis.executors import LocalPool
from swarm.analysis.result_files import read_table
from swarm.analysis.sweep_runs import run_sweep
from swarm.analysis.sweeps import load_sweep
from swarm.cli import main
from tests.support.procs import ROOT, swarm_command

THREE = ROOT / "tests" / "scenarios" / "three.toml"
PAPER = ROOT / "scenarios" / "paper.toml"


def swarm(*args, cwd, timeout=120):
    return subprocess.run(swarm_command() + list(args), capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.fixture(scope="module")
def long_sweep(tmp_path_factory):
    """Enough runs (paper.toml, about 0.1 s each) that a sweep can be stopped half-way through."""
    folder = tmp_path_factory.mktemp("long")
    (folder / "sweep.toml").write_text(f'seeds = {{ count = 30 }}\n[grid]\nscenario = ["{PAPER}"]\n')
    whole = folder / "whole.parquet"
    run_sweep(load_sweep(folder / "sweep.toml"), whole, LocalPool(1))
    return folder, read_table(whole).to_pylist()


def start_sweep(folder, output):
    command = [*swarm_command(), "sweep", "sweep.toml", "-o", output, "--jobs", "2"]
    return subprocess.Popen(
        command, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )


def wait_for_rows(path, count, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and len(path.read_bytes().splitlines()) >= count:
            return
        time.sleep(0.05)
    raise AssertionError(f"{path}: fewer than {count} rows after {timeout} s")


@pytest.mark.parametrize("how", ["ctrl-c", "kill"])
def test_a_sweep_stopped_mid_way_resumes_to_the_rows_of_an_uninterrupted_one(long_sweep, how):
    folder, whole = long_sweep
    output = f"{how}.parquet"
    journal = folder / f"{output}.journal"
    process = start_sweep(folder, output)
    try:
        wait_for_rows(journal, 5)
        os.killpg(process.pid, signal.SIGINT if how == "ctrl-c" else signal.SIGKILL)
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=10)
    if how == "ctrl-c":  # the rows so far written to the Parquet file, and said so
        assert process.returncode == 130 and "run the same command to resume" in err
        kept = len(read_table(folder / output))
        assert not journal.exists()
    else:  # killed: no Parquet file, the journal holds the rows
        assert process.returncode == -signal.SIGKILL and not (folder / output).exists()
        kept = len(journal.read_text().splitlines())
    assert 5 <= kept < 30
    resumed = swarm("sweep", "sweep.toml", "-o", output, "--jobs", "2", cwd=folder)
    assert resumed.returncode == 0, resumed.stderr
    assert f"30 runs; {kept} already in {output}; {30 - kept} run in" in resumed.stdout
    assert read_table(folder / output).to_pylist() == whole and not journal.exists()


def test_progress_on_a_pipe_is_a_line_every_tenth_with_the_time_left(tmp_path):
    (tmp_path / "sweep.toml").write_text(f'seeds = {{ count = 10 }}\n[grid]\nscenario = ["{THREE}"]\n')
    done = swarm("sweep", "sweep.toml", "-o", "rows.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 10 and lines[0].startswith("1/10 runs, ") and lines[0].endswith(" left")
    assert lines[-1].startswith("10/10 runs, ")
    assert (
        done.stdout.splitlines()
        == [
            done.stdout.splitlines()[0],
            "rows: rows.csv",
        ]
        and "sweep.toml: 1 configs × 10 seeds = 10 runs; 0 already in rows.csv; 10 run in" in done.stdout
    )
    assert len(read_table(tmp_path / "rows.csv")) == 10


def test_progress_on_a_terminal_without_tqdm_is_one_line_rewritten(monkeypatch):
    import io

    from swarm.cli import progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setitem(sys.modules, "tqdm", None)  # not installed
    screen = Terminal()
    show = progress.eta_progress(stream=screen)
    for done in range(1, 4):
        show(done, 3)
    assert screen.getvalue().count("\r") == 3 and screen.getvalue().endswith("\n")
    assert "3/3 runs" in screen.getvalue()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["nope.toml"], "swarm sweep: error: nope.toml: no such file"),
        (["bad.toml"], "swarm sweep: error: bad.toml: grid.moving_step: expected moving steps in metres (> 0)"),
        (["good.toml", "-o", "rows.json"], "--output rows.json: expected a .parquet or .csv file"),
        (["good.toml", "--address", "auto"], "--address is Ray's: use it with --executor ray"),
        (["good.toml", "--scheduler", "tcp://h:8786"], "--scheduler is Dask's: use it with --executor dask"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, message):
    (tmp_path / "good.toml").write_text(f'seeds = [0]\n[grid]\nscenario = ["{THREE}"]\n')
    (tmp_path / "bad.toml").write_text(f'seeds = [0]\n[grid]\nscenario = ["{THREE}"]\nmoving_step = [0]\n')
    done = swarm("sweep", *args, cwd=tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1 and message in done.stderr, done.stderr


@pytest.mark.parametrize(("executor", "module"), [("ray", "ray"), ("dask", "distributed")])
def test_a_cluster_executor_not_installed_is_one_line_saying_how_to_install_it(
    tmp_path, monkeypatch, capsys, executor, module
):
    (tmp_path / "good.toml").write_text(f'seeds = [0]\n[grid]\nscenario = ["{THREE}"]\n')
    monkeypatch.setitem(sys.modules, module, None)  # what an import finds when the package is not installed
    assert main(["sweep", str(tmp_path / "good.toml"), "-o", str(tmp_path / "r.csv"), "--executor", executor]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--executor {executor}: " in err and "pip install 'swarm-soma[cluster]'" in err


def test_plot_writes_a_chart_and_a_bad_column_is_one_line_listing_the_columns(tmp_path):
    (tmp_path / "sweep.toml").write_text(
        f'seeds = {{ count = 3 }}\n[grid]\nscenario = ["{THREE}"]\nmoving_step = [0.5, 0.7]\n'
        'planner = ["soma", "greedy"]\n'
    )
    assert swarm("sweep", "sweep.toml", "-o", "rows.parquet", "--jobs", "2", cwd=tmp_path).returncode == 0
    for image in ("fig.png", "fig.svg"):
        done = swarm(
            "plot", "rows.parquet", "--x", "moving_step", "--y", "steps", "--hue", "planner", "-o", image, cwd=tmp_path
        )
        assert done.returncode == 0, done.stderr
        assert done.stdout == f"{image}: steps against moving_step, 2 line(s), 4 points, 12 rows\n"
        assert (tmp_path / image).stat().st_size > 10_000
    assert (tmp_path / "fig.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "fig.svg").read_text().lstrip().startswith("<?xml")
    bad = swarm("plot", "rows.parquet", "--x", "moving_step", "--y", "clearance", cwd=tmp_path)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1
    assert (
        "swarm plot: error: rows.parquet: no column 'clearance' (columns: config_hash, scenario, moving_step, "
        in bad.stderr
    )
    assert "min_clearance" in bad.stderr and not (tmp_path / "rows-clearance.png").exists()
