"""An output never replaces a file of another kind, nor one funicular did not write,
unless ``--overwrite`` says so; a file of the kind the command writes is replaced.

A result over a model, JSON over a drawing, a figure over one's notes: refused
before any work with exit 2, a message saying what the file is and that
``--overwrite`` replaces it, and the file kept byte for byte. Re-running a
command onto its own earlier output stays allowed, and ``--overwrite`` never
lets an output replace an input.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from funicular.cli import main
from funicular.examples import build
from funicular.io.kinds import kind_of
from funicular.io.model_file import write_model
from funicular.io.result import write_result
from funicular.solvers.static import solve
from output_inputs import GOALS_TEXT


@pytest.fixture
def folder(tmp_path, monkeypatch):
    """A model, its result, goals, a drawing of one's own and notes, in the current folder."""
    monkeypatch.chdir(tmp_path)
    model = build("three-bar")
    write_model(tmp_path / "m.json", model)
    write_model(tmp_path / "other-model.json", model)
    write_result(tmp_path / "r.json", model, solve(model))
    (tmp_path / "goals.json").write_text(GOALS_TEXT)
    (tmp_path / "drawing.obj").write_text("v 0 0 0\nv 1 0 0\nl 1 2\n")
    (tmp_path / "notes.txt").write_text("mine\n")
    assert main(["export", "m.json", "-o", "compas.json"]) == 0
    return tmp_path


def _copy(folder: Path, source: str, target: str) -> None:
    (folder / target).write_bytes((folder / source).read_bytes())


# (command line, the target, what is already there, the message's words for it and for the output)
REFUSED = [
    (["solve", "m.json", "-o", "other-model.json"], "other-model.json", None,
     "a funicular model file", "a result file"),
    (["simulate", "m.json", "-o", "goals.json"], "goals.json", None,
     "a funicular goals file", "a result file"),
    (["simulate", "m.json", "--record", "rec.npz"], "rec.npz", "notes.txt",
     "a file funicular did not write", "a frames file"),
    (["example", "three-bar", "-o", "r.json"], "r.json", None,
     "a funicular result file", "a model file"),
    (["export", "m.json", "-f", "compas", "-o", "other-model.json"], "other-model.json", None,
     "a funicular model file", "a COMPAS JSON export"),
    (["export", "r.json", "-o", "drawing.obj"], "drawing.obj", None,
     "a file funicular did not write", "an OBJ export"),
    (["export", "r.json", "-o", "x.csv"], "x.csv", "notes.txt",
     "a file funicular did not write", "a CSV table"),
    (["import", "compas.json", "-o", "r.json"], "r.json", None,
     "a funicular result file", "a model file"),
    (["remedy", "m.json", "--tension-only", "-o", "goals.json"], "goals.json", None,
     "a funicular goals file", "a result file"),
    (["length-true", "m.json", "-o", "compas.json"], "compas.json", None,
     "a funicular COMPAS JSON export", "a result file"),
    (["statics", "m.json", "--plot", "p.png"], "p.png", "notes.txt",
     "a file funicular did not write", "a figure"),
    (["buckling", "m.json", "--section", "*=EI:250", "--plot", "p.svg"], "p.svg", "m.json",
     "a funicular model file", "a figure"),
    (["optimize", "m.json", "--goals", "goals.json", "-o", "other-model.json"],
     "other-model.json", None, "a funicular model file", "a result file"),
    (["optimize", "m.json", "--goals", "goals.json", "--figure", "fig"], "fig.svg", "notes.txt",
     "a file funicular did not write", "a figure"),
]  # fmt: skip


def _flag(argv: list[str], target: str) -> str:
    for option, value in zip(argv, argv[1:], strict=False):
        if value == target or f"{value}.svg" == target:
            return option
    raise AssertionError(target)


@pytest.mark.parametrize(("argv", "target", "content", "found", "wanted"), REFUSED)
def test_another_kind_is_refused_and_overwrite_replaces_it(
    folder, capsys, argv, target, content, found, wanted
):
    if content is not None:
        _copy(folder, content, target)
    before = (folder / target).read_bytes()
    names = sorted(p.name for p in folder.iterdir())
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert err == (
        f"funicular: error: {_flag(argv, target)} {target!r} is {found}, not {wanted}; "
        "--overwrite replaces it\n"
    )
    assert "optimising" not in out and "converged" not in out  # before any work
    assert (folder / target).read_bytes() == before
    assert sorted(p.name for p in folder.iterdir()) == names
    assert main([*argv, "--overwrite"]) in (0, 1)
    assert (folder / target).read_bytes() != before
    assert kind_of(folder / target) is not None  # now a file of the kind it should be


def test_run_refuses_a_standing_json_it_did_not_write(folder, capsys):
    (folder / "out").mkdir()
    (folder / "out" / "standing.json").write_text('{"mine": true}\n')
    assert main(["run", "m.json", "--no-figures", "-o", "out"]) == 2
    out, err = capsys.readouterr()
    assert err == (
        "funicular: error: -o 'out' holds standing.json, which is a file funicular did not "
        "write, not a result file; --overwrite replaces it\n"
    )
    assert "converged" not in out  # refused before solving
    assert (folder / "out" / "standing.json").read_text() == '{"mine": true}\n'
    assert sorted(p.name for p in (folder / "out").iterdir()) == ["standing.json"]
    assert main(["run", "m.json", "--no-figures", "-o", "out", "--overwrite"]) == 0
    assert kind_of(folder / "out" / "standing.json") == "result"


@pytest.mark.parametrize(
    "argv",
    [
        ["solve", "m.json", "-o", "again.json"],
        ["example", "three-bar", "-o", "again.json"],
        ["export", "r.json", "-o", "again.obj"],
        ["export", "r.json", "-o", "again.csv"],
        ["export", "r.json", "-o", "again.dxf"],
        ["export", "r.json", "-o", "again.glb"],
        ["export", "r.json", "-f", "compas", "-o", "again.json"],
        ["simulate", "m.json", "--record", "again.npz", "--max-steps", "5"],
        ["statics", "m.json", "--plot", "again.png"],
        ["run", "m.json", "-o", "again", "--export", "obj,csv,compas"],
    ],
)
def test_a_command_run_again_replaces_its_own_outputs(folder, capsys, argv):
    first = main(argv)
    assert first in (0, 1)
    capsys.readouterr()
    assert main(argv) == first
    assert "error" not in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["solve", "m.json", "-o", "m.json", "--overwrite"],
        ["export", "m.json", "-f", "compas", "-o", "m.json", "--overwrite"],
        ["example", "three-bar", "--overwrite", "-o", "three.json"],
    ],
)
def test_overwrite_never_replaces_an_input(folder, capsys, argv):
    before = (folder / "m.json").read_bytes()
    code = main(argv)
    if "example" in argv:  # no input: the flag is taken among the parameters
        assert code == 0 and kind_of(folder / "three.json") == "model"
        return
    assert code == 2
    assert capsys.readouterr().err == (
        "funicular: error: -o 'm.json' is the same file as the model file 'm.json': "
        "an output never replaces an input\n"
    )
    assert (folder / "m.json").read_bytes() == before
