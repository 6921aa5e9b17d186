"""Interrupting a sweep keeps every finished row; resuming it gives the uninterrupted table."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from funicular.errors import ModelError
from funicular.sweep import plan_sweep, read_journal, read_table, run_sweep

VARY = ["rest_length_scale=1.0:1.2:5", "stiffness_scale=0.5,1,2"]


def small_plan(**kwargs):
    return plan_sweep("grid-25", VARY, fixed={"n": 6, "inset": 1}, **kwargs)


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_interrupted_then_resumed_sweep_equals_the_uninterrupted_one(tmp_path, fmt):
    if fmt == "parquet":
        pytest.importorskip("pyarrow", reason="Parquet tables need pyarrow (the sweep extra)")
    full = run_sweep(small_plan(chain=2), tmp_path / "full", fmt=fmt)
    seen = []

    def interrupt_after_two_tasks(outputs):
        seen.append([o["variant"] for o in outputs])
        if len(seen) == 2:
            raise KeyboardInterrupt

    cut = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(small_plan(chain=2), cut, fmt=fmt, on_task=interrupt_after_two_tasks)
    kept = read_table(cut / f"table.{fmt}")
    assert [r["variant"] for r in kept] == [v for task in seen for v in task]
    assert kept == [r for r in read_table(full.table) if r["variant"] in {*seen[0], *seen[1]}]

    # a write torn by a crash leaves half a line: resume drops it
    with open(cut / "rows.jsonl", "a", encoding="utf-8") as fh:
        fh.write('{"variant": 7, "conver')
    resumed = run_sweep(small_plan(chain=2), cut, fmt=fmt, resume=True)
    assert resumed.skipped == len(kept) and resumed.solved == 15 - len(kept)
    assert resumed.table.read_bytes() == full.table.read_bytes()
    assert len((cut / "rows.jsonl").read_text().splitlines()) == 15


def test_a_finished_sweep_resumed_solves_nothing(tmp_path):
    run_sweep(small_plan(), tmp_path / "s", fmt="csv")
    again = run_sweep(small_plan(), tmp_path / "s", fmt="csv", resume=True)
    assert (again.solved, again.skipped) == (0, 15)


def test_a_folder_holding_a_sweep_is_not_overwritten_nor_resumed_with_other_arguments(tmp_path):
    run_sweep(small_plan(), tmp_path / "s", fmt="csv")
    before = (tmp_path / "s" / "rows.jsonl").read_bytes()
    with pytest.raises(ModelError, match="already holds a sweep; pass resume=True to continue it"):
        run_sweep(small_plan(), tmp_path / "s", fmt="csv")
    with pytest.raises(ModelError, match=r"holds a different sweep \(chain was 8, now 3\)"):
        run_sweep(small_plan(chain=3), tmp_path / "s", fmt="csv", resume=True)
    assert (tmp_path / "s" / "rows.jsonl").read_bytes() == before
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ModelError, match="exists and is not a sweep folder"):
        run_sweep(small_plan(), tmp_path / "other", fmt="csv")


@pytest.mark.slow
def test_ctrl_c_on_the_command_keeps_rows_and_resume_completes_it(tmp_path):
    args = ["grid-25", "--set", "n=12", "--set", "inset=2", "--vary", "rest_length_scale=1:1.3:20"]
    args += ["--chain", "1", "--format", "csv"]
    env = {**os.environ, "FUNICULAR_QUIET": "1"}
    command = [sys.executable, "-m", "funicular", "sweep", *args]
    reference = tmp_path / "reference"
    subprocess.run([*command, "-o", str(reference)], check=True, env=env, capture_output=True)

    out = tmp_path / "cut"
    # held after its first task until a file appears (never, here): the signal provably
    # reaches a sweep still running, however loaded the machine
    held = {**env, "FUNICULAR_SWEEP_HOLD": str(tmp_path / "go")}
    proc = subprocess.Popen(
        [*command, "-o", str(out)], env=held, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    journal = out / "rows.jsonl"
    deadline = time.monotonic() + 120
    while not (journal.exists() and journal.read_bytes().count(b"\n") >= 1):
        assert proc.poll() is None and time.monotonic() < deadline, "no row journalled"
        time.sleep(0.01)
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err.decode()
    assert "run the same command with --resume" in err.decode()
    kept = read_journal(journal)
    assert len(kept) == 1  # the first task's row, and none after the hold
    reference_rows = {r["variant"]: r for r in read_table(reference / "table.csv")}
    assert read_table(out / "table.csv") == [reference_rows[k] for k in sorted(kept)]

    done = subprocess.run(
        [*command, "-o", str(out), "--resume"], env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert f"{len(kept)} kept from before" in done.stdout
    assert (out / "table.csv").read_bytes() == (reference / "table.csv").read_bytes()
    assert json.loads((out / "sweep.json").read_text())["variants"] == 20


def test_without_pyarrow_the_table_is_csv_and_reads_back_the_same(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyarrow.parquet", None)  # import now fails
    report = run_sweep(small_plan(), tmp_path / "s")
    assert report.table.name == "table.csv"
    assert read_table(report.table) == report.rows
    with pytest.raises(ModelError, match="a Parquet table needs pyarrow"):
        run_sweep(small_plan(), tmp_path / "t", fmt="parquet")
