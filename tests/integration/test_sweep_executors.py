"""A sweep gives the same rows on the local process pool, on Ray and on Dask: 2 scenarios × 3 moving steps × 20
seeds (120 runs of small, fast scenarios). The clusters are local ones, started and closed by the fixtures; without
Ray or Dask installed (the cluster extra) their tests are skipped."""

import pytest

from swarm.analysis.executors import DaskExecutor, LocalPool, RayExecutor
from swarm.analysis.result_files import read_table
from swarm.analysis.sweep_runs import run_sweep
from swarm.analysis.sweeps import load_sweep
from swarm.cli import main
from tests.support.procs import ROOT

SWEEP = f"""
description = "2 scenarios × 3 moving steps × 20 seeds"
seeds = {{ first = 0, count = 20 }}
[grid]
scenario = ["{ROOT / "tests" / "scenarios" / "three.toml"}", "{ROOT / "scenarios" / "paper.toml"}"]
moving_step = [0.5, 0.6, 0.7]
"""


@pytest.fixture(scope="module")
def sweep_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("sweep") / "sweep.toml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def local_rows(sweep_path, tmp_path_factory):
    output = tmp_path_factory.mktemp("local") / "rows.parquet"
    outcome = run_sweep(load_sweep(sweep_path), output, LocalPool(2))
    assert outcome.ran == 120
    return read_table(output).to_pylist()


def test_the_local_pool_gives_the_rows_of_one_process(sweep_path, local_rows, tmp_path):
    assert len(local_rows) == 120 and len({(r["config_hash"], r["seed"]) for r in local_rows}) == 120
    assert all(r["caught"] for r in local_rows)
    main(["sweep", str(sweep_path), "-o", str(tmp_path / "one.parquet"), "--jobs", "1", "--quiet"])
    assert read_table(tmp_path / "one.parquet").to_pylist() == local_rows


@pytest.fixture
def ray_cluster():
    ray = pytest.importorskip("ray", reason="Ray is not installed (pip install 'swarm-soma[cluster]')")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()


@pytest.mark.timeout(240)
def test_ray_gives_the_same_rows(sweep_path, local_rows, ray_cluster, tmp_path):
    output = tmp_path / "ray.parquet"
    executor = RayExecutor()  # joins the cluster this process is connected to, and leaves it up
    try:
        assert run_sweep(load_sweep(sweep_path), output, executor).ran == 120
    finally:
        executor.close()
    assert ray_cluster.is_initialized()
    assert read_table(output).to_pylist() == local_rows


@pytest.fixture
def dask_scheduler():
    distributed = pytest.importorskip("distributed", reason="Dask is not installed (pip install 'swarm-soma[cluster]')")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        yield cluster.scheduler_address
    finally:
        cluster.close()


@pytest.mark.timeout(240)
def test_dask_gives_the_same_rows_through_the_command_line(sweep_path, local_rows, dask_scheduler, tmp_path, capsys):
    output = tmp_path / "dask.parquet"
    code = main(["sweep", str(sweep_path), "-o", str(output), "--executor", "dask", "--scheduler", dask_scheduler])
    assert code == 0
    assert "120 run in" in capsys.readouterr().out
    assert read_table(output).to_pylist() == local_rows


@pytest.mark.timeout(120)
def test_a_local_dask_cluster_of_jobs_workers_is_started_and_closed(sweep_path, tmp_path):
    pytest.importorskip("distributed", reason="Dask is not installed (pip install 'swarm-soma[cluster]')")
    import dask

    executor = DaskExecutor(jobs=2)
    try:
        assert executor.label == "dask (local, 2 workers)"
        results = dict(executor.map_unordered(pow, [(2, 3), (3, 2)]))
        # its workers do not sample the running task's stack (the profiler took the GIL from the runs)
        settings = executor.client.run(lambda: dask.config.get("distributed.worker.profile.enabled"))
    finally:
        executor.close()
    assert results == {0: 8, 1: 9} and executor.cluster.status.name == "closed"
    assert list(settings.values()) == [False, False]
