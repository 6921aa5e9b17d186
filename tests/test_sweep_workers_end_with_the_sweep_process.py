"""A sweep's worker pool ends with the sweep: killed (SIGKILL) or terminated (SIGTERM).

SIGKILL leaves no chance to clean up, so the workers must notice on their own
that the process feeding them is gone; SIGTERM is an interruption like Ctrl-C (exit 143):
the pool is stopped, the journal keeps every finished row, and resuming gives
the uninterrupted table.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from funicular.sweep import plan_sweep, read_journal, read_table, run_sweep
from funicular.sweep.runners import process_alive

ARGS = ["grid-25", "--set", "n=24", "--set", "inset=2", "--vary", "rest_length_scale=1:1.3:60"]
ARGS += ["--chain", "1", "--format", "csv", "--workers", "2"]


def descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (children, grandchildren, ...), read from /proc."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_bytes()
        except OSError:
            continue
        fields = stat[stat.rindex(b")") + 2 :].split()
        parents[int(entry.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def start_sweep(out: Path) -> tuple[subprocess.Popen, set[int]]:
    """A sweep on two pool workers, once they have finished a task; with its processes.

    The sweep is held after its first task until a file appears (never, here: see
    ``FUNICULAR_SWEEP_HOLD`` in :mod:`funicular.sweep.run`), so that it is provably
    still running when the test signals it, however loaded the machine.
    """
    env = {**os.environ, "FUNICULAR_QUIET": "1", "FUNICULAR_SWEEP_HOLD": str(out) + ".go"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "funicular", "sweep", *ARGS, "-o", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    journal = out / "rows.jsonl"
    deadline = time.monotonic() + 120
    below: set[int] = set()
    while True:
        assert proc.poll() is None, "the sweep ended before it could be interrupted"
        below = descendants(proc.pid)
        # the pool's workers are the fork server's children: grandchildren of the sweep
        if journal.exists() and journal.read_bytes().count(b"\n") >= 1 and len(below) >= 4:
            break
        missing = f"no row, or not a fork server, a resource tracker and 2 workers: {below}"
        assert time.monotonic() < deadline, missing
        time.sleep(0.01)
    return proc, below


def survivors(pids: set[int], within: float) -> set[int]:
    deadline = time.monotonic() + within
    alive = {p for p in pids if process_alive(p)}
    while alive and time.monotonic() < deadline:
        time.sleep(0.05)
        alive = {p for p in alive if process_alive(p)}
    return alive


@pytest.mark.slow
def test_sigkill_of_the_sweep_leaves_no_process_of_its_pool(tmp_path):
    proc, below = start_sweep(tmp_path / "s")
    proc.kill()
    proc.communicate(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    assert survivors(below, within=15) == set()


@pytest.mark.slow
def test_sigterm_stops_the_pool_keeps_the_rows_and_resume_completes_the_table(tmp_path):
    out = tmp_path / "s"
    proc, below = start_sweep(out)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err.decode()
    assert "funicular: terminated" in err.decode()
    assert "run the same command with --resume" in err.decode()
    assert survivors(below, within=15) == set()
    assert sorted(p.name for p in out.iterdir()) == [
        "forms",
        "rows.jsonl",
        "sweep.json",
        "table.csv",
    ]
    assert not [p for p in (out / "forms").iterdir() if not p.name.endswith(".npz")]
    kept = read_journal(out / "rows.jsonl")
    assert 1 <= len(kept) < 60
    assert [r["variant"] for r in read_table(out / "table.csv")] == sorted(kept)

    env = {**os.environ, "FUNICULAR_QUIET": "1"}
    command = [sys.executable, "-m", "funicular", "sweep", *ARGS, "-o", str(out), "--resume"]
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert f"{len(kept)} kept from before" in done.stdout
    plan = plan_sweep(
        "grid-25", ["rest_length_scale=1:1.3:60"], fixed={"n": 24, "inset": 2}, chain=1
    )
    reference = run_sweep(plan, tmp_path / "reference", fmt="csv", forms=False)
    assert (out / "table.csv").read_bytes() == reference.table.read_bytes()


def test_a_pool_worker_ends_when_the_process_it_watches_ends(tmp_path):
    """The lifeline on its own: a process watching a short-lived one ends right after it."""
    code = (
        "import sys, time\n"
        "from funicular.sweep.runners import die_with\n"
        "die_with(int(sys.argv[1]), interval=0.05)\n"
        "time.sleep(60)\n"
    )
    watched = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(1)"])
    watcher = subprocess.Popen([sys.executable, "-c", code, str(watched.pid)])
    watched.wait(timeout=30)
    started = time.monotonic()
    assert watcher.wait(timeout=30) == 1
    assert time.monotonic() - started < 10
