"""How ``cli.main`` ends a command that raises.

Bad input (a FunicularError, any ValueError or OSError) is one line
``funicular: error: ...`` and exit 2; an exception nobody expected is a bug:
its traceback is printed with a request to report it, exit 1. Ctrl-C exits
130, a closed pipe 0.
"""

from __future__ import annotations

import errno
import io
import sys

import pytest

from funicular.cli import main
from funicular.commands import examples as examples_command
from funicular.errors import ModelError


def _raising(exc: BaseException):
    def run(args):
        raise exc

    return run


@pytest.mark.parametrize(
    ("exc", "message"),
    [
        (ModelError("spring 3 joins particle 1 to itself"), "spring 3 joins particle 1 to itself"),
        (ValueError("tolerance must be a positive number, got -1"), "tolerance must be a posi"),
        (
            FileNotFoundError(errno.ENOENT, "No such file or directory", "m.json"),
            "No such file or directory: 'm.json'",
        ),
        (PermissionError(errno.EACCES, "Permission denied", "/r.json"), "Permission denied: '/r"),
        (OSError("disk on fire"), "disk on fire"),
    ],
)
def test_value_and_os_errors_are_one_line_and_exit_2(monkeypatch, capsys, exc, message):
    monkeypatch.setattr(examples_command, "run", _raising(exc))
    assert main(["examples"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"funicular: error: {message}")
    assert err.count("\n") == 1 and "Traceback" not in err


def test_an_unexpected_exception_shows_where_it_came_from_and_asks_for_a_report(
    monkeypatch, capsys
):
    monkeypatch.setattr(examples_command, "run", _raising(ZeroDivisionError("float division")))
    assert main(["examples"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):")
    assert "ZeroDivisionError: float division" in err
    assert "in _raising" not in err and "in run" in err  # the frame that raised
    assert err.rstrip().endswith(
        "funicular: internal error: this is a bug in funicular; please report it "
        "with the command line and the traceback above"
    )


def test_out_of_memory_is_bad_input_not_a_bug(monkeypatch, capsys):
    monkeypatch.setattr(examples_command, "run", _raising(MemoryError()))
    assert main(["examples"]) == 2
    assert capsys.readouterr().err == (
        "funicular: error: out of memory (the model is too big for this machine)\n"
    )


def test_ctrl_c_exits_130(monkeypatch, capsys):
    monkeypatch.setattr(examples_command, "run", _raising(KeyboardInterrupt()))
    assert main(["examples"]) == 130
    assert capsys.readouterr().err == "funicular: interrupted\n"


def test_ctrl_c_while_the_command_is_still_being_imported_exits_130(monkeypatch, capsys):
    import funicular.cli as cli

    def interrupted(only=None):  # Ctrl-C lands while the command's module is imported
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "build_parser", interrupted)
    assert main(["examples"]) == 130
    assert capsys.readouterr() == ("", "funicular: interrupted\n")


def test_ctrl_c_while_python_imports_the_command_line_exits_130():
    import subprocess

    # the package imported, its command line not yet: an interrupt raised by that import
    code = (
        "import sys, builtins; real = builtins.__import__\n"
        "def imp(name, *a, **k):\n"
        "    if name == 'cli' or name.endswith('.cli'): raise KeyboardInterrupt\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = imp\n"
        "import runpy; runpy.run_module('funicular', run_name='__main__')\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert (proc.returncode, proc.stdout, proc.stderr) == (130, "", "funicular: interrupted\n")


def test_a_closed_pipe_exits_0_quietly(monkeypatch):
    stderr = io.StringIO()  # main closes stderr so that Python's exit says nothing more
    monkeypatch.setattr(sys, "stderr", stderr)
    monkeypatch.setattr(examples_command, "run", _raising(BrokenPipeError()))
    assert main(["examples"]) == 0
    assert stderr.closed


@pytest.mark.parametrize(
    ("argv", "code", "message"),
    [
        (["--version"], 0, None),
        (["solve", "--help"], 0, None),
        (["nonsense"], 2, "funicular: error: COMMAND: invalid choice: 'nonsense'"),
        (["solve"], 2, "the following arguments are required: model"),
        (["solve", "three-bar", "--tolerance"], 2, "funicular: error: --tolerance: expected one"),
        (["solve", "three-bar", "--frobnicate"], 2, "unrecognized arguments: --frobnicate"),
    ],
)
def test_parsing_ends_return_their_code_instead_of_exiting(capsys, argv, code, message):
    assert main(argv) == code
    captured = capsys.readouterr()
    if message is not None:
        assert message in captured.err
    assert "Traceback" not in captured.err
