"""Run a sweep into its output folder: check, open the runner, journal every task, tabulate."""

from __future__ import annotations

import json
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
from .runners import _check_scheduler, _run_dask, _run_pool, _run_sequential
from .table import _json_line, read_journal, table_format, write_table

__all__ = ["SweepReport", "run_sweep"]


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


def _check_spec(old: dict[str, Any], new: dict[str, Any], directory: Path) -> None:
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
) -> SweepReport:
    """Solve every variant of ``plan`` and write the output folder (see the module doc).

    Parameters
    ----------
    plan : SweepPlan
    directory : path
        The output folder (created).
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

    Returns
    -------
    SweepReport
    """
    started = time.perf_counter()
    directory = Path(directory)
    fmt = fmt or table_format()
    if fmt not in ("parquet", "csv"):
        raise ModelError(f"table format must be 'parquet' or 'csv', got {fmt!r}")
    if fmt == "parquet" and table_format() != "parquet":
        raise ModelError(
            "a Parquet table needs pyarrow: pip install 'funicular[sweep]', or use csv"
        )
    if workers is not None and int(workers) < 1:
        raise ModelError(f"workers must be >= 1, got {workers!r}")
    if scheduler is not None:
        _check_scheduler(scheduler)
    spec = plan.spec()
    spec_path, journal_path = directory / "sweep.json", directory / "rows.jsonl"
    if spec_path.exists():
        if not resume:
            raise ModelError(
                f"{directory} already holds a sweep; pass --resume to continue it, "
                "or choose another output folder"
            )
        try:
            old = json.loads(spec_path.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise ModelError(f"{spec_path}: cannot read it ({exc})") from None
        _check_spec(old, spec, directory)
    elif directory.exists() and any(directory.iterdir()):
        raise ModelError(f"{directory} exists and is not a sweep folder; choose another one")
    directory.mkdir(parents=True, exist_ok=True)
    write_json_atomic(spec_path, spec)
    done = read_journal(journal_path) if resume else {}
    done = {k: v for k, v in done.items() if 0 <= k < len(plan.variants)}
    # rewrite the journal without a torn line, so appends start on a clean line
    write_text_atomic(journal_path, "".join(_json_line(done[k]) for k in sorted(done)))
    pending = [t for t in plan.tasks if not all(v in done for v in t)]
    skipped = len(done)
    if forms:
        (directory / "forms").mkdir(exist_ok=True)
    if results:
        (directory / "results").mkdir(exist_ok=True)
    table_path = directory / f"table.{fmt}"

    if scheduler is not None:
        runner_name = "dask " + (scheduler if isinstance(scheduler, str) else "client")
        outputs_iter = _run_dask(plan, pending, forms, results, scheduler, workers)
    elif workers and int(workers) > 1 and len(pending) > 1:
        runner_name = f"{int(workers)} local processes"
        outputs_iter = _run_pool(plan, pending, forms, results, int(workers))
    else:
        runner_name = "this process"
        outputs_iter = _run_sequential(plan, pending, forms, results)

    solved = 0
    last_table = time.monotonic()
    fd = os.open(journal_path, os.O_WRONLY | os.O_APPEND)
    try:
        if progress:
            progress(len(done), len(plan.variants))
        for outputs in outputs_iter:
            for out in outputs:
                name = f"variant-{out['variant']:05d}"
                if "form" in out:
                    _write_form(directory / "forms" / f"{name}.npz", out["form"])
                if "result" in out:
                    write_json_atomic(directory / "results" / f"{name}.json", out["result"])
            os.write(fd, "".join(_json_line(out["row"]) for out in outputs).encode("utf-8"))
            os.fsync(fd)
            for out in outputs:
                done[out["variant"]] = out["row"]
            solved += len(outputs)
            if progress:
                progress(len(done), len(plan.variants))
            if on_task:
                on_task(outputs)
            if time.monotonic() - last_table >= table_interval:
                write_table(table_path, done.values(), spec)
                last_table = time.monotonic()
    finally:
        os.close(fd)
        close = getattr(outputs_iter, "close", None)
        if close:
            close()
        # the journal is the record: the table holds exactly its rows, even when interrupted
        done = read_journal(journal_path)
        write_table(table_path, done.values(), spec)
    rows = [done[k] for k in sorted(done)]
    return SweepReport(
        directory=directory,
        table=table_path,
        rows=rows,
        solved=solved,
        skipped=skipped,
        seconds=time.perf_counter() - started,
        runner=runner_name,
    )
