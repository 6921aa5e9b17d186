"""Who solves the tasks: one task in order (warm starts), this process, a pool, a Dask cluster."""

from __future__ import annotations

import ctypes
import hashlib
import json
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

import numpy as np

from .. import _validate
from ..errors import FunicularError, ModelError, SolverError
from .metrics import empty_row, variant_metrics
from .plan import SweepPlan, variant_model

__all__ = ["DaskRunner", "PoolRunner", "Runner", "die_with", "make_runner", "solve_task"]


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
    from ..solvers.convex import applies as convex_applies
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
            if previous is not None and not model.is_force_density:  # linear: no start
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
            if convex_applies(model):  # a tension-only variant: the convex route
                kwargs["method"] = "auto"
            result = solve(model, warm_start=start, structure=structure, **kwargs)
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
class Runner:
    """Solves a sweep's tasks somewhere; opened before any output is written.

    A runner is used as ``open()`` (start or connect what it needs, so that a
    runner that cannot work is refused while nothing is on disk yet), then
    ``run(tasks)`` (yields each task's outputs as it finishes, in any order),
    then ``close(interrupted)`` (stops what it started; when interrupted, at
    once, without waiting for the tasks in flight).
    """

    name = "this process"

    def __init__(self, plan: SweepPlan, *, forms: bool, results: bool) -> None:
        self.plan = plan
        self.forms = forms
        self.results = results

    def open(self) -> None:
        """Start or connect what the runner needs."""

    def run(self, tasks: Sequence[tuple]) -> Iterator[list[dict[str, Any]]]:
        """Each task's outputs (see :func:`solve_task`), as the tasks finish."""
        for task in tasks:
            yield solve_task(self.plan, task, forms=self.forms, results=self.results)

    def close(self, interrupted: bool = False) -> None:
        """Stop what :meth:`open` started."""


# the plan of a pool worker, set once by its initializer (tasks then carry only indices)
_WORKER_PLAN: SweepPlan | None = None


def _pool_init(plan: SweepPlan, sweep_pid: int) -> None:
    global _WORKER_PLAN
    # Ctrl-C reaches the whole process group; the sweep's process handles it (and ends
    # the workers): a worker's own KeyboardInterrupt would only print its traceback
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _WORKER_PLAN = plan
    die_with(sweep_pid)


def _start_uninterrupted(start: Callable[[], Any]) -> Any:
    """``start()``, a step that starts processes, with Ctrl-C and SIGTERM held until it ends.

    Two things make a process started while the sweep is interrupted print a
    traceback. One: Ctrl-C reaches the whole process group, so a fork server that
    sees it while it imports prints its KeyboardInterrupt. SIGINT is blocked in this
    thread meanwhile, and a process started inherits the block (across fork and
    exec): the fork server and the workers forked from it never see it. Two: a
    start interrupted half-way leaves a worker the pool does not know of, and so
    does not end; it reads its start after the sweep has gone and fails. So a SIGINT
    or SIGTERM that arrives meanwhile is recorded, and acted on (by the handler it
    had) once ``start`` has returned: the workers are then known and stopped.
    """
    signals = [signal.SIGINT, signal.SIGTERM]
    came: list[int] = []
    handlers: dict[int, Any] = {}
    if threading.current_thread() is threading.main_thread():
        handlers = {
            s: signal.signal(s, lambda signum, _frame: came.append(signum)) for s in signals
        }
    blocked = hasattr(signal, "pthread_sigmask")
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if blocked else None
    try:
        return start()
    finally:
        if blocked:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        for signum, handler in handlers.items():
            signal.signal(signum, handler)
        for signum in dict.fromkeys(came):  # each signal once, in the order it came
            handler = handlers[signum]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                signal.raise_signal(signum)


def _pool_task(task: tuple, forms: bool, results: bool) -> list[dict[str, Any]]:
    if _WORKER_PLAN is None:
        raise SolverError("a sweep pool worker was started without its plan")
    return solve_task(_WORKER_PLAN, task, forms=forms, results=results)


def die_with(pid: int, interval: float = 0.2) -> threading.Thread:
    """End this process when process ``pid`` ends, however it ends (SIGKILL included).

    A pool worker waits on its task queue forever once the sweep that fed it
    is gone, so it must watch for that itself: on Linux the kernel sends it
    SIGKILL when its parent dies (``prctl(PR_SET_PDEATHSIG)``; the parent of a
    fork-server worker is the fork server), and everywhere a daemon thread
    checks every ``interval`` seconds that ``pid`` (the sweep's process) is
    still alive and ends the process when it is not. Returns the thread.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no libc to call: the thread below still watches
            pass
    thread = threading.Thread(
        target=_watch, args=(pid, interval), name="funicular-sweep-lifeline", daemon=True
    )
    thread.start()
    return thread


_PR_SET_PDEATHSIG = 1


def process_alive(pid: int) -> bool:
    """Whether process ``pid`` exists and has not ended (a zombie has ended)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, under another user
        return True
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except OSError:  # no /proc here: the signal test is all there is
        return True
    return stat[stat.rindex(b")") + 2 :][:1] not in (b"Z", b"X")


def _watch(pid: int, interval: float) -> None:
    # bounded by the life of the watched process; ends this one when that ends
    while process_alive(pid):
        time.sleep(interval)
    os._exit(1)


class PoolRunner(Runner):
    """Tasks on a local process pool whose workers end with the sweep's process.

    A pool whose worker died is started again (``restarts`` times) and the
    tasks it had not finished are submitted again.
    """

    def __init__(self, plan: SweepPlan, *, forms: bool, results: bool, workers: int,
                 restarts: int = 2) -> None:  # fmt: skip
        super().__init__(plan, forms=forms, results=results)
        self.workers = int(workers)
        self.restarts = int(restarts)
        self.name = f"{self.workers} local processes"
        self._pool = None
        self._context = None

    def open(self) -> None:
        import multiprocessing

        # workers fork from a server that has the solver imported (spawn where fork is missing)
        if "forkserver" in multiprocessing.get_all_start_methods():
            from multiprocessing import forkserver, resource_tracker

            self._context = multiprocessing.get_context("forkserver")
            self._context.set_forkserver_preload(["funicular.sweep", "funicular.solvers.static"])
            # the resource tracker first: starting it unblocks SIGINT in this thread
            resource_tracker.ensure_running()
            _start_uninterrupted(forkserver.ensure_running)  # its workers inherit the block
        else:
            self._context = multiprocessing.get_context("spawn")

    def _start_pool(self):
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(
            max_workers=self.workers,
            mp_context=self._context,
            initializer=_pool_init,
            initargs=(self.plan, os.getpid()),
        )
        return self._pool

    def run(self, tasks: Sequence[tuple]) -> Iterator[list[dict[str, Any]]]:
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        remaining = list(tasks)
        for _ in range(self.restarts + 1):
            pool = self._start_pool()
            # submitting starts the workers (spawned ones inherit the blocked SIGINT too)
            futures = _start_uninterrupted(
                lambda pool=pool: {
                    pool.submit(_pool_task, task, self.forms, self.results): task
                    for task in remaining
                }
            )
            broken = False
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
            self._stop_pool(interrupted=broken)
            if not broken:
                return
        raise SolverError(
            f"worker processes died {self.restarts + 1} times; the rows finished so far are "
            "kept: run the sweep again with resume=True"
        )

    def _stop_pool(self, interrupted: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if interrupted:  # do not wait for the tasks in flight: end the workers now
            processes = list((getattr(pool, "_processes", None) or {}).values())
            for process in processes:
                if process.is_alive():
                    process.kill()
            for process in processes:
                process.join(timeout=10)
            # a worker killed while it sent a result leaves the pool's reader waiting for the
            # rest of the message; closing this process's end of the result pipe ends the wait
            # (the reader sees the end of the pipe and the pool shuts down as broken)
            writer = getattr(getattr(pool, "_result_queue", None), "_writer", None)
            if writer is not None:
                writer.close()
        pool.shutdown(wait=True, cancel_futures=True)

    def close(self, interrupted: bool = False) -> None:
        self._stop_pool(interrupted)


class DaskRunner(Runner):
    """Tasks on a Dask cluster: a ``LocalCluster`` of its own, a scheduler's address, or a client.

    ``open`` starts the cluster or connects to the scheduler (within
    ``connect_timeout`` seconds), so that an unreachable scheduler is refused
    before anything is written. Dask reruns the task of a worker that dies.
    """

    def __init__(self, plan: SweepPlan, *, forms: bool, results: bool, scheduler: Any,
                 workers: int | None = None, connect_timeout: float = 10.0) -> None:  # fmt: skip
        super().__init__(plan, forms=forms, results=results)
        check_scheduler(scheduler)
        self.scheduler = scheduler
        self.workers = workers
        self.connect_timeout = float(connect_timeout)
        self.name = "dask " + (scheduler if isinstance(scheduler, str) else "client")
        self._client = None
        self._cluster = None

    def open(self) -> None:
        from distributed import Client, LocalCluster

        if self.scheduler == "local":
            self._cluster = LocalCluster(
                n_workers=self.workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",
            )
            self._client = Client(self._cluster)
        elif isinstance(self.scheduler, str):
            try:
                self._client = Client(self.scheduler, timeout=f"{self.connect_timeout}s")
            except (OSError, TimeoutError) as exc:
                raise SolverError(
                    f"could not reach the Dask scheduler at {self.scheduler}: {exc}"
                ) from None
        else:
            self._client = self.scheduler  # an existing distributed.Client

    def run(self, tasks: Sequence[tuple]) -> Iterator[list[dict[str, Any]]]:
        from distributed import as_completed

        client = self._client
        plan = self.plan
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
                forms=self.forms,
                results=self.results,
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
                        "so far are kept: run the sweep again with resume=True"
                    ) from None
                yield outputs
        finally:
            for future in futures:
                future.cancel()

    def close(self, interrupted: bool = False) -> None:
        client, self._client = self._client, None
        cluster, self._cluster = self._cluster, None
        if client is not None and client is not self.scheduler:
            client.close()
        if cluster is not None:
            cluster.close()


def check_scheduler(scheduler: Any) -> None:
    """Refuse a scheduler that cannot work before anything is written."""
    if isinstance(scheduler, str) and scheduler != "local" and "://" not in scheduler:
        raise ModelError(f"scheduler {scheduler!r}: give tcp://HOST:PORT or 'local'")
    try:
        import distributed  # noqa: F401
    except ImportError:
        raise ModelError(
            "scheduler needs dask.distributed: pip install 'funicular[sweep]'"
        ) from None


def make_runner(
    plan: SweepPlan,
    *,
    forms: bool,
    results: bool,
    workers: int | None,
    scheduler: Any,
    pending: int,
    connect_timeout: float = 10.0,
) -> Runner:
    """The runner the options ask for: Dask with ``scheduler``, a pool with ``workers`` > 1
    (and more than one task ``pending``), else this process."""
    if workers is not None and (not _validate.is_number(workers) or int(workers) < 1):
        raise ModelError(f"workers must be >= 1, got {workers!r}")
    if scheduler is not None:
        return DaskRunner(plan, forms=forms, results=results, scheduler=scheduler,
                          workers=workers, connect_timeout=connect_timeout)  # fmt: skip
    if workers and int(workers) > 1 and pending > 1:
        return PoolRunner(plan, forms=forms, results=results, workers=int(workers))
    return Runner(plan, forms=forms, results=results)
