"""Who solves the tasks: one task in order (warm starts), this process, a pool, a Dask cluster."""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from ..errors import FunicularError, ModelError, SolverError
from .metrics import empty_row, variant_metrics
from .plan import SweepPlan, variant_model

__all__ = ["solve_task"]


def solve_task(
    plan: SweepPlan, task: Sequence[int], *, forms: bool = True, results: bool = False
) -> list[dict[str, Any]]:
    """Solve the variants of one task in order, each warm-started from the last.

    Returns one dict per variant: ``row`` (the table row), ``form`` (positions,
    forces, ends; when ``forms``) and ``result`` (the result file document; when
    ``results``). A variant that fails is recorded in its row (``error``), and
    the next one starts from its drawn form.
    """
    with _one_thread():
        return _solve_task(plan, task, forms, results)


def _one_thread():
    """BLAS and OpenMP on one thread, as on Dask's workers: the same rounding on every runner.

    A sweep runs in parallel across variants, not inside one; without threadpoolctl
    the libraries keep their own settings.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1)


def _solve_task(plan: SweepPlan, task: Sequence[int], forms: bool, results: bool) -> list:
    from ..io.result import result_document
    from ..solvers.static import solve
    from ..structure import build_structure

    outputs = []
    previous = None  # (model, result) of the last converged variant
    structure = None
    for variant in task:
        out: dict[str, Any] = {"variant": int(variant)}
        try:
            model = variant_model(plan, variant)
        except Exception as exc:  # a bad value is this variant's failure, not the sweep's
            out["row"] = empty_row(plan, variant, f"bad parameter: {_words(exc)}")
            outputs.append(out)
            previous = None
            continue
        try:
            start = None
            if previous is not None:
                pm, pr = previous
                if np.array_equal(pm.springs_ends, model.springs_ends) and np.array_equal(
                    pm.fixed, model.fixed
                ):
                    start = np.where(model.fixed, model.positions, pr.positions)
            if structure is None or not structure.matches(model.springs_ends, model.fixed):
                structure = build_structure(model.springs_ends, model.fixed)
            # one thread for the factorisation as well: solve() would otherwise give the
            # sparse back end every core (and PARDISO's rounding depends on its thread count)
            kwargs = {
                "tolerance": plan.tolerance,
                "max_iterations": plan.max_iterations,
                "factor_threads": 1,
            }
            result = solve(model, positions=start, structure=structure, **kwargs)
            warm = start is not None
            if warm and not result.converged:
                result = solve(model, structure=structure, **kwargs)
                warm = False
        except Exception as exc:  # the solver's failure is recorded, the sweep goes on
            out["row"] = empty_row(plan, variant, f"solver error: {_words(exc)}")
            outputs.append(out)
            previous = None
            continue
        row = {"variant": int(variant), **plan.values(variant), **variant_metrics(model, result)}
        row["warm_start"] = warm
        out["row"] = row
        if forms:
            out["form"] = {
                "positions": np.asarray(result.positions, float),
                "forces": np.asarray(result.forces, float),
                "ends": np.asarray(model.springs_ends, np.int64),
            }
        if results:
            out["result"] = result_document(model, result, sweep_variant=int(variant))
        outputs.append(out)
        previous = (model, result) if result.converged else None
    return outputs


def _words(exc: BaseException) -> str:
    text = str(exc).strip()
    return text if isinstance(exc, FunicularError) and text else f"{type(exc).__name__}: {text}"


# ------------------------------------------------------------------ runners
def _run_sequential(plan, tasks, forms, results) -> Iterator[list[dict[str, Any]]]:
    for task in tasks:
        yield solve_task(plan, task, forms=forms, results=results)


_WORKER_PLAN: SweepPlan | None = None


def _pool_init(plan: SweepPlan) -> None:
    global _WORKER_PLAN
    _WORKER_PLAN = plan


def _pool_task(task: tuple, forms: bool, results: bool) -> list[dict[str, Any]]:
    assert _WORKER_PLAN is not None
    return solve_task(_WORKER_PLAN, task, forms=forms, results=results)


def _run_pool(
    plan, tasks, forms, results, workers: int, restarts: int = 2
) -> Iterator[list[dict[str, Any]]]:
    """Tasks on a local process pool; a pool whose worker died is restarted (``restarts`` times)
    and the tasks it had not finished are submitted again."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    # workers fork from a server that has the solver imported (spawn where fork is missing)
    if "forkserver" in multiprocessing.get_all_start_methods():
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["funicular.sweep", "funicular.solvers.static"])
    else:
        context = multiprocessing.get_context("spawn")
    remaining = list(tasks)
    for _ in range(restarts + 1):
        pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=context, initializer=_pool_init, initargs=(plan,)
        )
        broken = False
        try:
            futures = {pool.submit(_pool_task, task, forms, results): task for task in remaining}
            for future in as_completed(futures):
                try:
                    outputs = future.result()
                except BrokenProcessPool:
                    broken = True
                    break
                remaining.remove(futures[future])
                yield outputs
            if broken:  # keep what finished before the pool broke
                for future, task in futures.items():
                    if task in remaining and future.done() and future.exception() is None:
                        remaining.remove(task)
                        yield future.result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        if not broken:
            return
    raise SolverError(
        f"worker processes died {restarts + 1} times; the rows finished so far are kept: "
        "run the sweep again with --resume"
    )


def _run_dask(plan, tasks, forms, results, scheduler: str, workers: int | None):
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address="127.0.0.1:0",
        )
        client = Client(cluster)
    elif isinstance(scheduler, str):
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as exc:
            raise SolverError(f"could not reach the Dask scheduler at {scheduler}: {exc}") from None
    else:
        client = scheduler  # an existing distributed.Client
    try:
        token = hashlib.sha1(json.dumps(plan.spec(), sort_keys=True).encode()).hexdigest()[:10]
        shipped: Any = plan
        if len(pickle.dumps(plan)) > 1_000_000:
            # a big model goes to every worker once, not inside every task
            shipped = client.scatter(plan, broadcast=True, hash=False)
        futures = [
            client.submit(
                solve_task,
                shipped,
                task,
                forms=forms,
                results=results,
                key=f"funicular-sweep-{token}-{task[0]}-{time.monotonic_ns()}",
                pure=False,
                retries=2,
            )
            for task in tasks
        ]
        try:
            for future in as_completed(futures):
                try:
                    outputs = future.result()
                except Exception as exc:
                    raise SolverError(
                        f"a task failed on the Dask cluster ({_words(exc)}); the rows finished "
                        "so far are kept: run the sweep again with --resume"
                    ) from None
                yield outputs
        finally:
            for future in futures:
                future.cancel()
    finally:
        if client is not scheduler:
            client.close()
        if cluster is not None:
            cluster.close()


def _check_scheduler(scheduler: Any) -> None:
    """Refuse a scheduler that cannot work before anything is written."""
    if isinstance(scheduler, str) and scheduler != "local" and "://" not in scheduler:
        raise ModelError(f"--scheduler {scheduler!r}: give tcp://HOST:PORT or 'local'")
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ModelError(
            "--scheduler needs dask.distributed: pip install 'funicular[sweep]'"
        ) from None
