"""A sweep's rows files: Parquet and CSV, resumed (the rows there are skipped), after a clean stop or a sweep cut
off mid-write; the same rows as a sweep run in one go."""

import json

import pytest

from swarm.analysis.executors import LocalPool
from swarm.analysis.result_files import ResultFileError, RowFile, read_table
from swarm.analysis.sweep_runs import run_sweep
from swarm.analysis.sweeps import load_sweep
from tests.support.procs import ROOT

THREE = ROOT / "tests" / "scenarios" / "three.toml"


@pytest.fixture
def sweep(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(f'seeds = {{ count = 3 }}\n[grid]\nscenario = ["{THREE}"]\nmoving_step = [0.5, 0.7]\n')
    return load_sweep(path)


class Stop(Exception):
    pass


def stop_after(count):
    def progress(done, total):
        if done == count:
            raise Stop

    return progress


def rows_of(path):
    return read_table(path).to_pylist()


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_stopped_sweep_resumes_with_the_rows_it_had_and_ends_as_one_run_in_one_go(tmp_path, sweep, suffix):
    whole = tmp_path / f"whole{suffix}"
    outcome = run_sweep(sweep, whole, LocalPool(1))
    assert (outcome.runs, outcome.skipped, outcome.ran) == (6, 0, 6)
    resumed = tmp_path / f"resumed{suffix}"
    with pytest.raises(Stop):
        run_sweep(sweep, resumed, LocalPool(1), progress=stop_after(4))
    assert len(rows_of(resumed)) == 4
    assert not resumed.with_name(resumed.name + ".journal").exists()
    outcome = run_sweep(sweep, resumed, LocalPool(1))
    assert (outcome.runs, outcome.skipped, outcome.ran) == (6, 4, 2)
    assert sorted(rows_of(resumed), key=lambda r: (r["config_hash"], r["seed"])) == sorted(
        rows_of(whole), key=lambda r: (r["config_hash"], r["seed"])
    )
    if suffix == ".parquet":  # written in the sweep's order, whatever order the runs ended in
        assert rows_of(resumed) == rows_of(whole)
    assert run_sweep(sweep, resumed, LocalPool(1)).ran == 0


def test_a_parquet_sweep_killed_mid_write_leaves_a_journal_that_the_next_merges(tmp_path, sweep):
    whole = tmp_path / "whole.parquet"
    run_sweep(sweep, whole, LocalPool(1))
    rows = rows_of(whole)
    killed = tmp_path / "killed.parquet"
    journal = tmp_path / "killed.parquet.journal"
    # what a killed sweep leaves: no Parquet file yet, finished rows in the journal, the last one cut off
    journal.write_text("".join(json.dumps(r) + "\n" for r in rows[:3]) + json.dumps(rows[3])[:25])
    file = RowFile(killed, sweep.columns, [c.hash for c in sweep.configs])
    assert file.done == {(r["config_hash"], r["seed"]) for r in rows[:3]}
    file.close()
    assert rows_of(killed) == rows[:3] and not journal.exists()
    assert run_sweep(sweep, killed, LocalPool(1)).ran == 3
    assert rows_of(killed) == rows


def test_a_csv_cut_off_mid_row_loses_that_row_only(tmp_path, sweep):
    path = tmp_path / "rows.csv"
    run_sweep(sweep, path, LocalPool(1))
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:3]) + lines[3][:20])  # header, 2 rows, a third cut off
    outcome = run_sweep(sweep, path, LocalPool(1))
    assert (outcome.skipped, outcome.ran) == (2, 4)
    assert len(path.read_text().splitlines()) == 7
    assert len({(r["config_hash"], r["seed"]) for r in rows_of(path)}) == 6


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_a_rows_file_of_other_columns_is_a_one_line_error(tmp_path, sweep, suffix):
    path = tmp_path / f"rows{suffix}"
    run_sweep(sweep, path, LocalPool(1))
    other = sweep.columns[:2] + ("robots",) + sweep.columns[2:]
    with pytest.raises(ResultFileError) as caught:
        RowFile(path, other)
    assert "\n" not in str(caught.value) and str(caught.value).startswith(f"{path}: its columns are not")


def test_rows_files_are_parquet_or_csv_by_suffix(tmp_path):
    with pytest.raises(ResultFileError, match=r"rows\.json: expected a \.parquet or \.csv file"):
        RowFile(tmp_path / "rows.json", ("config_hash", "seed"))
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(ResultFileError, match=r"junk\.parquet: not a readable parquet file"):
        read_table(tmp_path / "junk.parquet")
