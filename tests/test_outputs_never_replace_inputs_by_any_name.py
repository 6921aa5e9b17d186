"""No command writes over one of its own inputs, whatever name the output gives it.

An output that is the same file as an input — by its name, relative or
absolute, through ``./`` or ``sub/../``, a symbolic link to the file or to
its folder, a hard link, or another letter case where the file system folds
case — is refused before any work with exit 2 and one line naming both, and
the input is left byte for byte as it was. Where the file system does not
fold case, the other case is another file and is written.
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.cli import main
from funicular.examples import build
from funicular.io.model_file import write_model
from funicular.io.result import write_result
from funicular.solvers.static import solve
from output_inputs import GOALS_TEXT


@functools.cache
def _template() -> dict[str, bytes]:
    """The inputs every case reads: a model, a result, goals, a COMPAS drawing."""
    folder = Path(tempfile.mkdtemp())
    model = build("three-bar")
    write_model(folder / "m.json", model)
    write_result(folder / "result.json", model, solve(model))
    (folder / "goals.json").write_text(GOALS_TEXT)
    assert _run(["export", str(folder / "m.json"), "-o", str(folder / "d.json")])[0] == 0
    files = {p.name: p.read_bytes() for p in folder.iterdir()}
    shutil.rmtree(folder)
    return files


def _files(folder: Path) -> None:
    """The inputs, a sub-folder and a symbolic link to the folder itself, in ``folder``."""
    for name, data in _template().items():
        (folder / name).write_bytes(data)
    (folder / "sub").mkdir()
    (folder / "linked").symlink_to(folder, target_is_directory=True)


@dataclass(frozen=True)
class Case:
    """A command line reading ``name`` (a file in the folder) and writing ``flag OUTPUT``."""

    name: str  # the input file
    what: str  # how the message names it
    flag: str
    suffix: str  # of the output
    argv: Callable[[str, str], list[str]]  # (input, output) -> the command line


CASES = {
    "solve": Case("m.json", "model file", "-o", ".json", lambda i, o: ["solve", i, "-o", o]),
    "simulate -o": Case(
        "m.json", "model file", "-o", ".json", lambda i, o: ["simulate", i, "-o", o]
    ),
    "simulate --record": Case(
        "m.json", "model file", "--record", ".npz", lambda i, o: ["simulate", i, "--record", o]
    ),
    "export": Case(
        "m.json", "model file", "-o", ".json", lambda i, o: ["export", i, "-f", "compas", "-o", o]
    ),
    "export a result": Case(
        "result.json", "result file", "-o", ".obj", lambda i, o: ["export", i, "-o", o]
    ),
    "import": Case("d.json", "drawing", "-o", ".json", lambda i, o: ["import", i, "-o", o]),
    "remedy": Case(
        "m.json", "model file", "-o", ".json", lambda i, o: ["remedy", i, "--tension-only", "-o", o]
    ),
    "length-true": Case(
        "m.json", "model file", "-o", ".json", lambda i, o: ["length-true", i, "-o", o]
    ),
    "optimize, the model": Case(
        "m.json",
        "model file",
        "-o",
        ".json",
        lambda i, o: ["optimize", i, "--goals", "goals.json", "-o", o],
    ),
    "optimize, the goals": Case(
        "goals.json",
        "goals file",
        "-o",
        ".json",
        lambda i, o: ["optimize", "m.json", "--goals", i, "-o", o],
    ),
    "statics": Case(
        "m.json", "model file", "--plot", ".png", lambda i, o: ["statics", i, "--plot", o]
    ),
    "buckling": Case(
        "m.json",
        "model file",
        "--plot",
        ".png",
        lambda i, o: ["buckling", i, "--section", "*=EI:250", "--plot", o],
    ),
}

#: Ways to reach the folder the input is in (from inside it).
FOLDERS = ["", "./", "sub/../", "./sub/./../", "linked/", "linked/sub/../", "{abs}/"]
#: Ways to name the file itself: its name, a symbolic link, a hard link, another case.
NAMES = ["name", "symlink", "hardlink", "case"]


def _alias(folder: Path, name: str, how: str, suffix: str, n: int) -> str | None:
    """A name for ``folder / name`` made ``how``, ending in ``suffix``; None when there is none."""
    if how == "name":
        return name if name.endswith(suffix) else None
    if how == "case":
        return name.upper() if name.endswith(suffix) else None  # .JSON: suffixes fold too
    alias = f"{how}-{n}{suffix}"
    if not (folder / alias).exists() and not (folder / alias).is_symlink():
        if how == "symlink":
            (folder / alias).symlink_to(folder / name)
        else:
            os.link(folder / name, folder / alias)
    return alias


def _run(argv: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(argv)
    return code, err.getvalue()


@contextlib.contextmanager
def _inside(folder: Path):
    before = os.getcwd()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(before)


def _spell(folder: Path, prefix: str, alias: str) -> str:
    return prefix.replace("{abs}", str(folder)) + alias


@settings(max_examples=60, deadline=None)
@given(
    command=st.sampled_from(sorted(CASES)),
    input_way=st.tuples(st.sampled_from(FOLDERS), st.sampled_from(["name", "symlink", "hardlink"])),
    output_way=st.tuples(st.sampled_from(FOLDERS), st.sampled_from(NAMES)),
)
def test_an_output_that_names_an_input_is_refused_and_the_input_kept(
    command, input_way, output_way
):
    case = CASES[command]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp).resolve()
        _files(folder)
        original = (folder / case.name).read_bytes()
        in_name = _alias(folder, case.name, input_way[1], Path(case.name).suffix, 0)
        out_way = output_way[1]
        out_name = _alias(folder, case.name, out_way, case.suffix, 1)
        if out_name is None:  # no such name with the output's suffix (a .png model)
            out_way, out_name = "hardlink", _alias(folder, case.name, "hardlink", case.suffix, 2)
        given_input = _spell(folder, input_way[0], in_name)
        given_output = _spell(folder, output_way[0], out_name)
        folds = (folder / case.name.upper()).exists()
        with _inside(folder):
            code, err = _run(case.argv(given_input, given_output))
        assert (folder / case.name).read_bytes() == original
        if out_way == "case" and not folds:
            # another file where case matters: written, not refused
            assert "an output never replaces an input" not in err
            return
        assert code == 2
        assert err == (
            f"funicular: error: {case.flag} {str(Path(given_output))!r} is the same file as the "
            f"{case.what} {given_input!r}: an output never replaces an input\n"
        )


@settings(max_examples=20, deadline=None)
@given(
    folder_way=st.sampled_from([".", "./", "sub/..", "linked", "linked/sub/..", "{abs}"]),
    name=st.sampled_from(["result.json", "standing.json"]),
)
def test_run_refuses_a_folder_where_it_would_write_over_its_input(folder_way, name):
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp).resolve()
        _files(folder)
        (folder / "result.json").rename(folder / name)
        original = (folder / name).read_bytes()
        out = folder_way.replace("{abs}", str(folder))
        with _inside(folder):
            code, err = _run(["run", name, "--no-figures", "-o", out])
        assert code == 2
        assert err == (
            f"funicular: error: -o {str(Path(out))!r} would write {name} over the result file "
            f"{name!r}: an output never replaces an input\n"
        )
        assert (folder / name).read_bytes() == original
        assert not [p for p in folder.iterdir() if p.name.startswith(".")]


def test_an_output_beside_the_input_under_another_name_is_written(tmp_path, monkeypatch):
    _files(tmp_path)
    monkeypatch.chdir(tmp_path)
    original = (tmp_path / "m.json").read_bytes()
    assert _run(["solve", "m.json", "-o", "sub/../r.json"])[0] == 0
    assert (tmp_path / "r.json").is_file()
    assert (tmp_path / "m.json").read_bytes() == original
