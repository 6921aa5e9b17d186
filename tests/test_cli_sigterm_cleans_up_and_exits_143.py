"""SIGTERM stops a command as Ctrl-C does: clean-up runs, exit 143, nothing left behind.

Each command runs in its own process (signals go to a process); the test
waits for the line the command prints before its long work, then sends
SIGTERM and checks the exit code, the message, and that the output folder
holds no result, no partial file and no hidden temporary file.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from funicular.cli import main

SRC = Path(__file__).resolve().parents[1] / "src"


def _start(argv: list[str], cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": f"{SRC}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return subprocess.Popen(
        [sys.executable, "-m", "funicular", *argv],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_line(process: subprocess.Popen, start: str, timeout: float = 120.0) -> list[str]:
    """Read stdout until a line starting with ``start`` (in a thread, with a timeout)."""
    lines: list[str] = []
    seen = threading.Event()

    def read() -> None:
        for line in process.stdout:
            lines.append(line)
            if line.startswith(start):
                seen.set()
                return

    threading.Thread(target=read, daemon=True).start()
    assert seen.wait(timeout), f"no line {start!r} in {lines!r}"
    return lines


def _terminate(process: subprocess.Popen) -> tuple[int, str]:
    # the line waited for is printed inside the command, after the SIGTERM handler is in
    # place and before its long work (seconds of CPU at the least): no sleep is needed
    assert process.poll() is None, "the command ended before it could be terminated"
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=120)
    return process.returncode, err


def test_sigterm_during_a_long_simulation_leaves_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    argv = ["simulate", "chain-40", "--until-still", "1e-300", "--max-steps", "1000000"]
    argv += ["-o", "out/r.json", "--record", "out/r.npz", "--gif", "out/r.gif"]
    process = _start(argv, tmp_path)
    _wait_for_line(process, "simulating chain-40")
    code, err = _terminate(process)
    assert code == 143
    assert err.strip() == "funicular: terminated"
    assert list(out.iterdir()) == []  # no result, no frames, no hidden staging folder


def test_sigterm_during_a_big_solve_leaves_nothing(tmp_path):
    model = tmp_path / "big.json"
    assert main(["example", "grid-25", "--n", "100", "-o", str(model)]) == 0
    out = tmp_path / "out"
    out.mkdir()
    process = _start(["solve", str(model), "-o", "out/r.json"], tmp_path)
    _wait_for_line(process, "as drawn")
    code, err = _terminate(process)
    assert code == 143
    assert err.strip() == "funicular: terminated"
    assert list(out.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json", "out"]


def test_in_process_sigterm_is_a_keyboard_interrupt_and_the_handler_is_restored(
    monkeypatch, capsys, tmp_path
):
    """A command that SIGTERM interrupts while it writes exits 143 and leaves no staged file."""
    from funicular.commands import solve as solve_command
    from funicular.io.outputs import Outputs

    def write_then_get_killed(args):
        outputs = Outputs()
        target = outputs.file(args.output, "-o", suffixes=(".json",))
        with outputs.writing() as staged:
            staged(target).write_text("half")
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)  # the handler raises here
        raise AssertionError("not interrupted")

    monkeypatch.setattr(solve_command, "run", write_then_get_killed)
    before = signal.getsignal(signal.SIGTERM)
    code = main(["solve", "three-bar", "-o", str(tmp_path / "r.json")])
    assert code == 143
    assert capsys.readouterr().err == "funicular: terminated\n"
    assert list(tmp_path.iterdir()) == []
    assert signal.getsignal(signal.SIGTERM) is before


def test_a_command_that_swallows_the_interrupt_still_exits_143(monkeypatch, capsys):
    """``live`` catches KeyboardInterrupt to stop its server; SIGTERM still reads as 143."""
    from funicular.commands import examples as examples_command

    def catches(args):
        try:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
        except KeyboardInterrupt:
            print("stopping")
        return 0

    monkeypatch.setattr(examples_command, "run", catches)
    assert main(["examples"]) == 143
    out, err = capsys.readouterr()
    assert out == "stopping\n" and err == "funicular: terminated\n"


def test_sigterm_removes_a_temporary_another_thread_is_writing(monkeypatch, capsys, tmp_path):
    """Writes in flight outside the main thread (no finally runs there) are removed too."""
    from funicular.commands import examples as examples_command
    from funicular.io.atomic import atomic_output, temporaries

    writing, release = threading.Event(), threading.Event()

    def writer():
        with contextlib.suppress(RuntimeError), atomic_output(tmp_path / "r.json") as tmp:
            Path(tmp).write_text("half")
            writing.set()
            release.wait(30)
            raise RuntimeError("the writer gives up once released")

    def run(args):
        thread = threading.Thread(target=writer)
        thread.start()
        writing.wait(30)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)

    monkeypatch.setattr(examples_command, "run", run)
    try:
        assert main(["examples"]) == 143
        assert temporaries() == [] and list(tmp_path.iterdir()) == []
    finally:
        release.set()
    assert capsys.readouterr().err == "funicular: terminated\n"
