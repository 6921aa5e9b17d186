"""The sweep's table (Parquet or CSV) and its journal (one JSON line per finished variant)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from ..model import write_text_atomic
from .metrics import METRICS

__all__ = ["best_variant", "read_journal", "read_table", "table_format", "write_table"]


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


def read_journal(path: str | os.PathLike) -> dict[int, dict[str, Any]]:
    """The rows of a journal, by variant; a torn last line (an interrupted write) is dropped."""
    rows: dict[int, dict[str, Any]] = {}
    path = Path(path)
    if not path.exists():
        return rows
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and isinstance(row.get("variant"), int):
                rows[row["variant"]] = row
    return rows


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
