"""A sweep's table is the same to the last bit in this process, a process pool and on Dask.

One real ``dask.distributed.LocalCluster`` with two worker processes (loopback
only) serves the whole module; one test kills a worker in the middle of a sweep.
"""

import os
import signal

import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.sweep import plan_sweep, read_table, run_sweep

distributed = pytest.importorskip(
    "distributed", reason="dask.distributed is the sweep extra: pip install 'funicular[sweep]'"
)
pytest.importorskip("pyarrow", reason="Parquet tables need pyarrow (the sweep extra)")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address="127.0.0.1:0",
    )
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def grid_plan(chain=3):
    return plan_sweep(
        "grid-25",
        ["rest_length_scale=1.0:1.15:4", "stiffness_scale=0.5,1,2"],
        fixed={"n": 8, "inset": 1},
        chain=chain,
    )


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    return run_sweep(grid_plan(), tmp_path_factory.mktemp("sequential"))


def assert_same_table(a, b):
    assert a.table.read_bytes() == b.table.read_bytes()
    assert read_table(a.table) == read_table(b.table)


def test_sequential_sweep_converges_with_warm_starts(sequential):
    rows = sequential.rows
    assert [r["variant"] for r in rows] == list(range(12))
    assert all(r["converged"] and r["error"] == "" for r in rows)
    # each task of three starts cold, the next two from their neighbour
    assert [r["warm_start"] for r in rows] == [False, True, True] * 4


def test_local_cluster_gives_the_sequential_table_to_the_last_bit(sequential, client, tmp_path):
    assert len(client.scheduler_info()["workers"]) == 2
    report = run_sweep(grid_plan(), tmp_path / "dask", scheduler=client)
    assert report.runner == "dask client"
    assert_same_table(report, sequential)


def test_process_pool_gives_the_sequential_table_to_the_last_bit(sequential, tmp_path):
    report = run_sweep(grid_plan(), tmp_path / "pool", workers=2)
    assert report.runner == "2 local processes"
    assert_same_table(report, sequential)


def test_a_net_big_enough_for_parallel_factorisation_gives_the_same_table(client, tmp_path):
    # at the paper's 26×26 size a sparse back end would factorise on every core in this
    # process and on one in Dask's workers, and PARDISO's rounding follows its thread count
    plan = plan_sweep("grid-25", ["rest_length_scale=1.0,1.1", "stiffness_scale=1,2"], chain=2)
    here = run_sweep(plan, tmp_path / "here")
    assert all(r["converged"] for r in here.rows)
    assert_same_table(run_sweep(plan, tmp_path / "dask", scheduler=client), here)


def test_killing_a_worker_mid_sweep_loses_no_finished_row(sequential, client, tmp_path):
    plan = plan_sweep(
        "grid-25",
        ["rest_length_scale=1.0:1.15:4", "stiffness_scale=0.5,1,2"],
        fixed={"n": 8, "inset": 1},
        chain=1,  # twelve small tasks, so that some are still to run when the worker dies
    )
    reference = run_sweep(plan, tmp_path / "reference")
    killed = []
    finished_before_kill = []

    def kill_a_busy_worker(outputs):
        if killed:
            return
        finished_before_kill.extend(out["variant"] for out in outputs)
        busy = [addr for addr, keys in client.processing().items() if keys]
        pids = client.run(os.getpid)
        victim = (busy or sorted(pids))[0]
        os.kill(pids[victim], signal.SIGKILL)
        killed.append(victim)

    report = run_sweep(plan, tmp_path / "killed", scheduler=client, on_task=kill_a_busy_worker)
    assert killed and finished_before_kill
    assert [r["variant"] for r in report.rows] == list(range(12))
    assert_same_table(report, reference)
    # the rows of tasks finished before the kill stay in the journal exactly once
    lines = (tmp_path / "killed" / "rows.jsonl").read_text().splitlines()
    assert len(lines) == 12
    client.wait_for_workers(2, timeout=60)  # the nanny restarts the worker


def test_command_sends_the_sweep_to_a_scheduler_address(sequential, client, tmp_path, capsys):
    address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    out = tmp_path / "tcp"
    args = ["sweep", "grid-25", "--set", "n=8", "--set", "inset=1", "--chain", "3"]
    args += ["--vary", "rest_length_scale=1.0:1.15:4", "--vary", "stiffness_scale=0.5,1,2"]
    assert main([*args, "-o", str(out), "--scheduler", address]) == 0
    assert f"on Dask ({address})" in capsys.readouterr().out
    assert (out / "table.parquet").read_bytes() == sequential.table.read_bytes()


def test_command_starts_a_local_cluster_of_its_own(tmp_path, capsys):
    out = tmp_path / "local"
    args = ["sweep", "chain-40", "--set", "n=6", "--vary", "gravity=5,10", "-o", str(out)]
    assert main([*args, "--scheduler", "local", "--workers", "1"]) == 0
    reference = run_sweep(plan_sweep("chain-40", ["gravity=5,10"], fixed={"n": 6}), tmp_path / "r")
    assert (out / "table.parquet").read_bytes() == reference.table.read_bytes()


def test_a_scheduler_that_is_no_address_is_refused(tmp_path):
    with pytest.raises(ModelError, match="scheduler 'cluster7': give tcp://HOST:PORT or 'local'"):
        run_sweep(grid_plan(), tmp_path / "s", scheduler="cluster7")
    assert not (tmp_path / "s").exists()


def test_a_pool_worker_killed_mid_sweep_is_replaced_and_no_row_is_lost(sequential, tmp_path):
    psutil = pytest.importorskip("psutil", reason="psutil finds the pool's processes")
    plan = plan_sweep(
        "grid-25",
        ["rest_length_scale=1.0:1.15:4", "stiffness_scale=0.5,1,2"],
        fixed={"n": 8, "inset": 1},
        chain=3,
    )
    killed = []

    def kill_a_pool_worker(outputs):
        if killed:
            return
        me = psutil.Process()
        # the pool's workers are forked by its fork server, a child of this process
        workers = [p for p in me.children(recursive=True) if p.ppid() != me.pid]
        if workers:
            workers[0].kill()
            killed.append(workers[0].pid)

    report = run_sweep(plan, tmp_path / "pool", workers=2, on_task=kill_a_pool_worker)
    assert killed
    assert_same_table(report, sequential)
    assert len((tmp_path / "pool" / "rows.jsonl").read_text().splitlines()) == 12
