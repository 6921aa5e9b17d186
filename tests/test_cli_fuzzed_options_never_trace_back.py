"""Random option values for every command: exit 0, 1 or 2, never a traceback; 2 writes nothing.

The commands are found as ``funicular`` finds them (:func:`funicular.cli.command_modules`)
and their options read from their own parsers, so a new command or option
is fuzzed without touching this file. Values mix what a careless or hostile
user types: nan, inf, negatives, zero, huge numbers, words, empty strings,
and paths to folders, missing folders, existing inputs and wrong suffixes.
Each example runs in-process in a fresh folder holding a tiny model and
result; the property: the exit code is 0, 1 or 2, stderr holds no
traceback, and an exit 2 leaves the folder exactly as it was. ``live``
serves until it is stopped and is left to its own tests.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular.cli import build_parser, command_modules, main
from funicular.examples import build, parameters
from funicular.io.model_file import write_model

#: Commands that run until they are stopped (a server), not fuzzed here.
SERVES_UNTIL_STOPPED = {"live"}

#: Tiny models, so that an accepted option set runs in a moment.
TARGETS = ["three-bar", "model.json", "result.json", "adir", "missing.json", "", "nope"]
SMALL_EXAMPLES = {"three-bar": {}, "catenary-7": {"masses": 3}, "chain-40": {"n": 6}}

NUMBERS = st.sampled_from(
    ["nan", "inf", "-inf", "-1", "0", "1e-300", "1e308", "-1e308", "2.5", "1", "3", "1e9", "x"]
) | st.integers(-5, 10**12).map(str)
PATHS = st.sampled_from(
    [
        "out/x.json",
        "out/x.png",
        "out/x.svg",
        "out/x.pdf",
        "out/x.gif",
        "out/x.npz",
        "out/x.dxf",
        "out/x.obj",
        "out/x.csv",
        "out/x.txt",
        "out/x",
        "out/",
        "out",
        "adir",
        "missing/x.json",
        "missing/deep/x",
        "model.json",
        "result.json",
        "",
    ]
)
WORDS = st.sampled_from(
    ["", "*=EI:2", "*=EI:-1", "CD=0.01", "CD=nan", "scale:2", "scale:-1", "dxf,obj", "local"]
    + ["tcp://127.0.0.1:1", "n=2,3", "rest_length_scale=1:1.1:2", "drawn", "rest", "x=1"]
)


def _optionals(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [
        a
        for a in parser._actions
        if a.option_strings and not isinstance(a, (argparse._HelpAction, argparse._VersionAction))
    ]


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


COMMANDS = sorted(m.NAME for m in command_modules() if m.NAME not in SERVES_UNTIL_STOPPED)
PARSERS = _subparsers()


def _value(action: argparse.Action) -> st.SearchStrategy[str]:
    if action.choices:
        return st.sampled_from([str(c) for c in action.choices]) | WORDS
    return NUMBERS | PATHS | WORDS


@st.composite
def _argv(draw, name: str) -> list[str]:
    parser = PARSERS[name]
    argv = [name]
    positionals = [a for a in parser._actions if not a.option_strings]
    remainder = False
    for action in positionals:
        if action.nargs == argparse.REMAINDER:
            remainder = True
        elif action.dest == "name":  # `example NAME`
            argv.append(draw(st.sampled_from([*SMALL_EXAMPLES, "nope", ""])))
        else:
            argv.append(draw(st.sampled_from(TARGETS)))
    for action in _optionals(parser):
        if not (action.required or draw(st.integers(0, 3)) == 0):
            continue
        flag = draw(st.sampled_from(action.option_strings))
        if action.nargs == 0:
            argv.append(flag)
        else:
            argv += [flag, draw(_value(action))]
    if remainder and draw(st.booleans()):  # an example's builder parameters
        example = argv[1] if argv[1] in SMALL_EXAMPLES else "three-bar"
        param = draw(st.sampled_from(sorted(parameters(example))))
        argv += ["--" + param.replace("_", "-"), draw(NUMBERS | WORDS)]
    return argv


def _snapshot(folder: Path) -> dict[str, tuple[int, int]]:
    return {
        str(p.relative_to(folder)): (p.stat().st_size, p.stat().st_mtime_ns)
        for p in sorted(folder.rglob("*"))
    }


def _workspace() -> Path:
    """A fresh folder with a tiny model, its result, an empty output folder and a folder."""
    folder = Path(tempfile.mkdtemp(prefix="funicular-fuzz-"))
    small = build("chain-40", **SMALL_EXAMPLES["chain-40"])
    write_model(folder / "model.json", small)
    from funicular.io.result import write_result
    from funicular.solvers.static import solve

    write_result(folder / "result.json", small, solve(small))
    (folder / "out").mkdir()
    (folder / "adir").mkdir()
    return folder


def _check(argv: list[str]) -> None:
    folder = _workspace()
    before = _snapshot(folder)
    cwd = os.getcwd()
    out, err = io.StringIO(), io.StringIO()
    try:
        os.chdir(folder)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
    finally:
        os.chdir(cwd)
    try:
        text = err.getvalue() if not err.closed else ""
        assert "Traceback" not in text, f"{argv}: {text}"
        assert code in (0, 1, 2), f"{argv}: exit {code}: {text}"
        if code == 2:
            assert _snapshot(folder) == before, f"{argv} exited 2 but wrote files: {text}"
    finally:
        shutil.rmtree(folder, ignore_errors=True)


FAST = settings(
    max_examples=8,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.mark.parametrize("name", COMMANDS)
def test_fuzzed_options_never_trace_back(name):
    @FAST
    @given(_argv(name))
    def check(argv):
        _check(argv)

    check()


@pytest.mark.slow
@pytest.mark.parametrize("name", COMMANDS)
def test_many_fuzzed_options_never_trace_back(name):
    @settings(FAST, max_examples=150, derandomize=False)
    @given(_argv(name))
    def check(argv):
        _check(argv)

    check()
