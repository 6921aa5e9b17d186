"""Ctrl-C on a pool sweep: "interrupted", exit 130, no worker's or fork server's traceback.

A terminal sends Ctrl-C to the whole process group: the sweep, its fork server and
its workers. Only the sweep's process may act on it (it stops the pool and keeps the
rows); the others ignore or block it, so that none prints a KeyboardInterrupt of its
own (a worker idle on its queue, or the fork server while it imports, would). The test holds the
sweep after its first task (``FUNICULAR_SWEEP_HOLD``: the sweep waits there until a
file appears, which it never does here), so the signal provably reaches a sweep still
running, whatever the load on the machine.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from funicular.sweep import read_journal
from funicular.sweep.runners import process_alive

ARGS = ["grid-25", "--set", "n=8", "--set", "inset=1", "--vary", "rest_length_scale=1:1.3:12"]
ARGS += ["--chain", "1", "--format", "csv", "--workers", "2"]


def group_members(pgid: int) -> set[int]:
    """The processes of process group ``pgid``, read from /proc."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_bytes()
            except OSError:
                continue
            fields = stat[stat.rindex(b")") + 2 :].split()
            if int(fields[2]) == pgid and fields[0] not in (b"Z", b"X"):
                found.add(int(entry.name))
    return found


def deaf_to_ctrl_c(pid: int) -> bool:
    """Whether process ``pid`` ignores or blocks SIGINT (from /proc/PID/status)."""
    status = dict(
        line.split(":\t", 1) for line in Path(f"/proc/{pid}/status").read_text().splitlines()
    )
    bit = 1 << (signal.SIGINT - 1)
    return bool((int(status["SigIgn"], 16) | int(status["SigBlk"], 16)) & bit)


def wait_for(condition, what: str, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


@pytest.mark.slow
def test_ctrl_c_to_the_process_group_of_a_pool_sweep_prints_interrupted_only(tmp_path):
    out = tmp_path / "s"
    env = {**os.environ, "FUNICULAR_QUIET": "1", "FUNICULAR_SWEEP_HOLD": str(tmp_path / "go")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "funicular", "sweep", *ARGS, "-o", str(out)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group, as a terminal's job
    )
    try:
        journal = out / "rows.jsonl"
        wait_for(lambda: journal.exists() and journal.read_bytes().count(b"\n") >= 1, "a row")
        assert proc.poll() is None  # held after its first task: still running
        members = group_members(proc.pid)
        assert len(members) >= 5, members  # the sweep, a resource tracker, a fork server, workers
        # only the sweep's process acts on Ctrl-C: its helpers ignore or block it
        assert [p for p in members - {proc.pid} if not deaf_to_ctrl_c(p)] == []
        os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C does
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
    assert proc.returncode == 130
    assert err.decode() == (
        f"interrupted: the rows finished are kept in {out}; run the same command with --resume "
        "to go on\nfunicular: interrupted\n"
    )
    assert len(read_journal(journal)) == 1
    wait_for(lambda: not any(process_alive(p) for p in members), "the pool to end", 30)


def child_status() -> str:
    """/proc/self/status of a child process."""
    code = "print(open('/proc/self/status').read())"
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout


class Terminated(Exception):
    pass


def terminated(signum, frame):
    raise Terminated


@pytest.mark.parametrize(("signum", "raised"), [(signal.SIGINT, KeyboardInterrupt),
                                                 (signal.SIGTERM, Terminated)])  # fmt: skip
def test_a_signal_while_processes_start_is_acted_on_once_they_have_started(signum, raised):
    from funicular.sweep.runners import _start_uninterrupted

    steps: list[str] = []

    def start() -> None:
        os.kill(os.getpid(), signum)
        child_status()  # a process started after the signal came
        steps.append("started")

    previous = signal.signal(signal.SIGTERM, terminated)
    try:
        with pytest.raises(raised):
            _start_uninterrupted(start)
        assert steps == ["started"]  # the interruption came after the start, not inside it
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        assert signal.getsignal(signal.SIGTERM) is terminated
        assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, set())
    finally:
        signal.signal(signal.SIGTERM, previous)


def test_a_process_started_meanwhile_has_ctrl_c_blocked():
    from funicular.sweep.runners import _start_uninterrupted

    status = _start_uninterrupted(child_status)
    blocked = next(line for line in status.splitlines() if line.startswith("SigBlk:"))
    assert int(blocked.split()[1], 16) & (1 << (signal.SIGINT - 1))
