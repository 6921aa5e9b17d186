"""Run a sweep into its output folder: check, open the runner, journal every task, tabulate.

For tests of interruption only: with the environment variable ``FUNICULAR_SWEEP_HOLD``
naming a file, the sweep holds after it has journalled its first task until that file
exists (at most :data:`HOLD_LIMIT` seconds), so that a signal sent then provably reaches a
sweep still running, however loaded the machine.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model import write_json_atomic, write_text_atomic
from .plan import SweepPlan
from .runners import make_runner
from .table import _json_line, read_journal, read_spec, table_format, write_table

__all__ = ["SweepReport", "run_sweep"]

#: The environment variable of the test hold (see the module notes) and its bound.
HOLD_ENV = "FUNICULAR_SWEEP_HOLD"
HOLD_LIMIT = 600.0


# --------------------------------------------------------------------- sweep
@dataclass
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes
    ----------
    directory : Path
    table : Path
        The table file written.
    rows : list of dict
        Every row of the table, sorted by variant.
    solved : int
        Variants solved in this run.
    skipped : int
        Variants kept from an earlier run (``resume``).
    seconds : float
    runner : str
    """

    directory: Path
    table: Path
    rows: list
    solved: int
    skipped: int
    seconds: float
    runner: str

    @property
    def failed(self) -> list[dict[str, Any]]:
        """Rows whose variant could not be solved (``error`` set) or did not converge."""
        return [r for r in self.rows if r["error"] or not r["converged"]]


def _write_form(path: Path, form: dict[str, np.ndarray]) -> None:
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **form)
    write_text_atomic(path, buffer.getvalue())


def _check_spec(old: Any, new: dict[str, Any], directory: Path) -> None:
    if not isinstance(old, dict):
        raise ModelError(f"{directory / 'sweep.json'}: not a sweep description (a JSON object)")
    for key in new:
        if old.get(key) != new[key]:
            raise ModelError(
                f"{directory} holds a different sweep ({key} was {old.get(key)!r}, "
                f"now {new[key]!r}); resume it with the same arguments or choose another folder"
            )


def run_sweep(
    plan: SweepPlan,
    directory: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    resume: bool = False,
    results: bool = False,
    forms: bool = True,
    fmt: str | None = None,
    progress: Callable[[int, int], None] | None = None,
    on_task: Callable[[list[dict[str, Any]]], None] | None = None,
    table_interval: float = 2.0,
    connect_timeout: float = 10.0,
) -> SweepReport:
    """Solve every variant of ``plan`` and write the output folder (see :mod:`funicular.sweep`).

    The steps: check the options and the folder (and, on resume, read its
    journal), open the runner (start the pool or the cluster, connect to the
    scheduler), and only then create the folder; then journal every task as
    it finishes and keep the table up to date; at the end, or when
    interrupted, close the runner and write the table of every journalled row.
    A run refused in the first two steps writes nothing.

    Parameters
    ----------
    plan : SweepPlan
    directory : path
        The output folder. It is created; its parent must exist.
    workers : int, optional
        Local processes (a process pool); with ``scheduler="local"`` the number
        of LocalCluster workers. None or 1: solve in this process.
    scheduler : str or distributed.Client, optional
        ``"local"`` (start a LocalCluster), ``tcp://HOST:PORT`` (an existing
        Dask scheduler) or a connected client.
    resume : bool
        Continue the sweep in ``directory``, skipping the tasks whose rows are
        all in its journal. Without it, a folder holding a sweep is refused.
    results : bool
        Also write every variant's result file to ``results/``.
    forms : bool
        Keep every variant's form in ``forms/`` (for the gallery; default True).
    fmt : {"parquet", "csv"}, optional
        Table format (default: Parquet when pyarrow is installed).
    progress : callable(done, total), optional
        Called after every task with the variants done so far.
    on_task : callable(outputs), optional
        Called after every task's rows are in the journal.
    table_interval : float
        Rewrite the table at most this often (seconds) during the sweep; it is
        always written at the end, also when interrupted.
    connect_timeout : float
        Seconds to wait for a scheduler given by address.

    Returns
    -------
    SweepReport

    Raises
    ------
    ModelError
        Bad options, a folder that holds something else or a different sweep,
        a journal that is not this sweep's; nothing is written then.
    SolverError
        The runner cannot start (an unreachable scheduler: nothing is written)
        or failed beyond its retries (the finished rows are kept).
    """
    started = time.perf_counter()
    directory = Path(directory)
    fmt = _table_format(fmt)
    spec = plan.spec()
    done = _check_folder(directory, spec, plan, resume)
    kept = len(done)
    pending = [t for t in plan.tasks if not all(v in done for v in t)]
    runner = make_runner(plan, forms=forms, results=results, workers=workers,
                         scheduler=scheduler, pending=len(pending),
                         connect_timeout=connect_timeout)  # fmt: skip
    runner.open()
    folder = _Folder(directory, spec, fmt)
    interrupted = True
    try:
        folder.create(done, forms=forms, results=results)
        solved = folder.record(
            runner.run(pending), done, len(plan.variants), progress, on_task, table_interval
        )
        interrupted = False
    finally:
        runner.close(interrupted=interrupted)
        done = folder.finish()
    return SweepReport(
        directory=directory,
        table=folder.table,
        rows=[done[k] for k in sorted(done)],
        solved=solved,
        skipped=kept,
        seconds=time.perf_counter() - started,
        runner=runner.name,
    )


def _table_format(fmt: str | None) -> str:
    fmt = fmt or table_format()
    if fmt not in ("parquet", "csv"):
        raise ModelError(f"fmt must be 'parquet' or 'csv', got {fmt!r}")
    if fmt == "parquet" and table_format() != "parquet":
        raise ModelError(
            "a Parquet table needs pyarrow: pip install 'funicular[sweep]', or use csv"
        )
    return fmt


def _check_folder(
    directory: Path, spec: dict[str, Any], plan: SweepPlan, resume: bool
) -> dict[int, dict[str, Any]]:
    """Refuse a folder the sweep cannot use; return the rows a resumed sweep keeps."""
    if not directory.parent.is_dir():
        raise ModelError(
            f"{directory}: the folder {directory.parent} does not exist; create it first"
        )
    spec_path = directory / "sweep.json"
    if directory.exists() and not directory.is_dir():
        raise ModelError(f"{directory} exists and is not a folder; choose another output folder")
    if not spec_path.exists():
        if directory.exists() and any(directory.iterdir()):
            raise ModelError(f"{directory} exists and is not a sweep folder; choose another one")
        return {}
    if not resume:
        raise ModelError(
            f"{directory} already holds a sweep; pass resume=True to continue it, "
            "or choose another output folder"
        )
    _check_spec(read_spec(spec_path), spec, directory)
    return read_journal(directory / "rows.jsonl", spec, plan.variants)


def _hold(path: str) -> None:
    """Wait until ``path`` exists, at most :data:`HOLD_LIMIT` seconds (the test hold)."""
    deadline = time.monotonic() + HOLD_LIMIT
    while not os.path.exists(path) and time.monotonic() < deadline:
        time.sleep(0.01)


class _Folder:
    """The output folder of one run: journal, forms, results and table."""

    def __init__(self, directory: Path, spec: dict[str, Any], fmt: str) -> None:
        self.directory = directory
        self.spec = spec
        self.journal = directory / "rows.jsonl"
        self.table = directory / f"table.{fmt}"
        self._fd: int | None = None

    def create(self, done: dict[int, dict[str, Any]], *, forms: bool, results: bool) -> None:
        """The folder, its description, the journal of the rows kept (no torn line)."""
        self.directory.mkdir(exist_ok=True)
        write_json_atomic(self.directory / "sweep.json", self.spec)
        write_text_atomic(self.journal, "".join(_json_line(done[k]) for k in sorted(done)))
        if forms:
            (self.directory / "forms").mkdir(exist_ok=True)
        if results:
            (self.directory / "results").mkdir(exist_ok=True)
        self._fd = os.open(self.journal, os.O_WRONLY | os.O_APPEND)

    def record(self, outputs_iter, done, total, progress, on_task, table_interval) -> int:
        """Journal every task's rows as it finishes; return how many variants were solved."""
        solved = 0
        last_table = time.monotonic()
        if progress:
            progress(len(done), total)
        try:
            for outputs in outputs_iter:
                self._write_task(outputs)
                for out in outputs:
                    done[out["variant"]] = out["row"]
                solved += len(outputs)
                if progress:
                    progress(len(done), total)
                if on_task:
                    on_task(outputs)
                if solved == len(outputs) and os.environ.get(HOLD_ENV):
                    _hold(os.environ[HOLD_ENV])
                if time.monotonic() - last_table >= table_interval:
                    write_table(self.table, done.values(), self.spec)
                    last_table = time.monotonic()
        finally:
            close = getattr(outputs_iter, "close", None)
            if close:
                close()
        return solved

    def _write_task(self, outputs: list[dict[str, Any]]) -> None:
        for out in outputs:
            name = f"variant-{out['variant']:05d}"
            if "form" in out:
                _write_form(self.directory / "forms" / f"{name}.npz", out["form"])
            if "result" in out:
                write_json_atomic(self.directory / "results" / f"{name}.json", out["result"])
        # one write per task, so an interruption keeps whole tasks (or tears the last line)
        os.write(self._fd, "".join(_json_line(out["row"]) for out in outputs).encode("utf-8"))
        os.fsync(self._fd)

    def finish(self) -> dict[int, dict[str, Any]]:
        """Close the journal and write the table of exactly its rows (also when interrupted)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if not self.journal.exists():
            return {}
        done = read_journal(self.journal, self.spec)
        write_table(self.table, done.values(), self.spec)
        return done
