"""The sweep's table (Parquet or CSV) and its journal (one JSON line per finished variant)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from ..errors import ModelError
from ..model import write_text_atomic
from .metrics import METRICS

__all__ = [
    "best_variant",
    "read_journal",
    "read_spec",
    "read_table",
    "table_format",
    "write_table",
]


# -------------------------------------------------------------------- table
def _columns(plan_spec: dict[str, Any]) -> list[tuple[str, str]]:
    cols = [("variant", "int")]
    for p in plan_spec["parameters"]:
        cols.append((p["name"], "int" if p["integer"] else "float"))
    cols.extend((name, kind) for name, (kind, _) in METRICS.items())
    return cols


def write_table(
    path: str | os.PathLike, rows: Iterable[dict[str, Any]], spec: dict[str, Any]
) -> Path:
    """Write ``rows`` (sorted by variant) as Parquet, or CSV when the path ends in .csv.

    The file is replaced atomically. Returns the path written.
    """
    path = Path(path)
    ordered = sorted(rows, key=lambda r: r["variant"])
    cols = _columns(spec)
    if path.suffix == ".csv":
        import csv
        import io

        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow([name for name, _ in cols])
        for row in ordered:
            writer.writerow(["" if row.get(name) is None else _cell(row[name]) for name, _ in cols])
        write_text_atomic(path, buffer.getvalue())
        return path
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = {"int": pa.int64(), "float": pa.float64(), "bool": pa.bool_(), "str": pa.string()}
    arrays = [pa.array([row.get(name) for row in ordered], type=types[kind]) for name, kind in cols]
    table = pa.table(arrays, names=[name for name, _ in cols])
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink)
    write_text_atomic(path, sink.getvalue().to_pybytes())
    return path


def _cell(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def read_table(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Read a sweep table (Parquet or CSV) back as a list of rows.

    CSV cells are typed back by the column names of :data:`METRICS`; parameter
    columns are read as int when every cell is a whole number written without
    a point, else as float.
    """
    path = Path(path)
    if path.suffix != ".csv":
        import pyarrow.parquet as pq

        return pq.read_table(path).to_pylist()
    import csv

    with open(path, newline="", encoding="utf-8") as fh:
        raw = list(csv.DictReader(fh))
    rows = []
    for r in raw:
        row: dict[str, Any] = {}
        for name, text in r.items():
            kind = METRICS.get(name, ("int" if name == "variant" else "number",))[0]
            if text == "" and kind != "str":
                row[name] = None
            elif kind == "bool":
                row[name] = text == "true"
            elif kind == "int":
                row[name] = int(text)
            elif kind == "float":
                row[name] = float(text)
            elif kind == "str":
                row[name] = text
            else:
                row[name] = int(text) if text.lstrip("-").isdigit() else float(text)
        rows.append(row)
    return rows


def read_spec(path: str | os.PathLike) -> dict[str, Any]:
    """A sweep's description (``sweep.json``), refused unless it describes a table.

    Raises
    ------
    ModelError
        Naming the file, when it cannot be read or is not a sweep's description.
    """
    path = Path(path)
    try:
        spec = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError) as exc:
        raise ModelError(f"{path}: cannot read it ({exc})") from None
    parameters = spec.get("parameters") if isinstance(spec, dict) else None
    good = (
        isinstance(parameters, list)
        and isinstance(spec.get("variants"), int)
        and all(
            isinstance(p, dict)
            and isinstance(p.get("name"), str)
            and isinstance(p.get("integer"), bool)
            for p in parameters
        )
    )
    if not good:
        raise ModelError(f"{path}: not the description of a sweep")
    return spec


def read_journal(
    path: str | os.PathLike,
    spec: dict[str, Any] | None = None,
    variants: Sequence[Sequence[Any]] | None = None,
) -> dict[int, dict[str, Any]]:
    """The rows of a journal, by variant (a later line of a variant replaces an earlier one).

    A torn last line (a write cut short) is dropped: that is what an
    interruption leaves. Anything else that is not a row this sweep wrote is
    refused: a line that is not a JSON object with an integer ``variant``, and,
    with ``spec`` (the sweep's ``sweep.json``), a row whose columns or types
    differ from the table's or whose variant is out of range; with
    ``variants`` (the plan's values), a row whose parameter values are not its
    variant's.

    Raises
    ------
    ModelError
        Naming the journal's line and what is wrong with it.
    """
    rows: dict[int, dict[str, Any]] = {}
    path = Path(path)
    if not path.exists():
        return rows
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    lines = data.split(b"\n")
    columns = dict(_columns(spec)) if spec is not None else None
    for number, line in enumerate(lines[:-1], start=1):  # lines[-1]: empty or torn
        row = _journal_row(line, f"{path} line {number}")
        if columns is not None:
            _check_row(row, columns, spec, variants, f"{path} line {number}")
        rows[row["variant"]] = row
    return rows


def _journal_row(line: bytes, where: str) -> dict[str, Any]:
    try:
        row = json.loads(line.decode("utf-8"))
    except (ValueError, RecursionError) as exc:  # bad UTF-8 or JSON, a number too long
        raise ModelError(f"{where}: not a row of a sweep journal ({_reason(exc)})") from None
    if not isinstance(row, dict):
        raise ModelError(f"{where}: not a row of a sweep journal (a JSON object is expected)")
    variant = row.get("variant")
    if isinstance(variant, bool) or not isinstance(variant, int):
        raise ModelError(f"{where}: the row has no integer 'variant'")
    return row


def _reason(exc: Exception) -> str:
    if isinstance(exc, UnicodeDecodeError):
        return "not UTF-8 text"
    if isinstance(exc, RecursionError):
        return "nested too deeply"
    return str(exc)


_TYPES: dict[str, tuple[type, ...]] = {
    "int": (int,),
    "float": (float, int),
    "bool": (bool,),
    "str": (str,),
}


def _check_row(
    row: dict[str, Any],
    columns: dict[str, str],
    spec: dict[str, Any],
    variants: Sequence[Sequence[Any]] | None,
    where: str,
) -> None:
    """Refuse a row that the table of ``spec`` cannot hold, or that is not its variant's."""
    variant = row["variant"]
    total = spec.get("variants")
    if isinstance(total, int) and not 0 <= variant < total:
        raise ModelError(f"{where}: variant {variant} is not one of the sweep's 0 to {total - 1}")
    extra = sorted(set(row) - set(columns))
    missing = [name for name in columns if name not in row]
    if extra or missing:
        what = f"unknown column {extra[0]!r}" if extra else f"no column {missing[0]!r}"
        raise ModelError(f"{where}: variant {variant} has {what}")
    nullable = {"int", "float"}
    for name, kind in columns.items():
        value = row[name]
        if value is None and kind in nullable and name != "variant":
            continue
        wrong = isinstance(value, bool) and kind != "bool" or not isinstance(value, _TYPES[kind])
        if not wrong and isinstance(value, int) and not isinstance(value, bool):
            wrong = not -(2**63) <= value < 2**63  # a table column holds 64-bit integers
        if wrong:
            raise ModelError(f"{where}: variant {variant}: {name} is {value!r}, not a {kind}")
    if variants is not None and 0 <= variant < len(variants):
        names = [p["name"] for p in spec["parameters"]]
        for name, expected in zip(names, variants[variant], strict=True):
            if row[name] != expected:
                raise ModelError(
                    f"{where}: variant {variant} has {name}={row[name]!r}, "
                    f"the sweep's variant {variant} has {name}={expected!r}"
                )


def best_variant(
    rows: Iterable[dict[str, Any]], metric: str = "load_path"
) -> dict[str, Any] | None:
    """The converged row with the smallest ``metric`` (ties: the lowest variant), or None."""
    candidates = [
        r
        for r in rows
        if r.get("converged") and r.get(metric) is not None and math.isfinite(float(r[metric]))
    ]
    if not candidates:
        return None
    return min(candidates, key=lambda r: (float(r[metric]), r["variant"]))


def table_format() -> str:
    """``parquet`` when pyarrow is installed, else ``csv``."""
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return "csv"
    return "parquet"


def _json_line(row: dict[str, Any]) -> str:
    return json.dumps(row, allow_nan=True, separators=(",", ":")) + "\n"
