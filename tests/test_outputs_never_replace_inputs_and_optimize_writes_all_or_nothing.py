"""``optimize`` plans its outputs as every other command: all checked before it
optimises, all written together at the end, or none.

A figure whose PNG would replace a folder, an empty ``-o`` or ``--figure``, a
``-o`` that is no JSON file: exit 2 before the optimisation starts, nothing
written. A failure or a SIGTERM while the figure is drawn leaves no result
behind either. ``import -o`` checks its suffix the same way.
"""

from __future__ import annotations

import json
import os
import signal

import pytest

from funicular.cli import main
from funicular.examples import build
from funicular.io.model_file import write_model
from output_inputs import GOALS_TEXT


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_model(tmp_path / "m.json", build("three-bar"))
    (tmp_path / "goals.json").write_text(GOALS_TEXT)
    return tmp_path


def _names(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["-o", "out.json", "--figure", "fig"],
         "--figure must name a file, but 'fig.png' is a folder"),
        (["-o", ""], "-o/--output must name a file, got an empty string"),
        (["-o", "out.json", "--figure", ""], "--figure must name a file, got an empty string"),
        (["--figure", " "], "--figure must name a file, got an empty string"),
        (["-o", "o.txt"], "-o/--output must end in .json, got 'o.txt'"),
        (["-o", "missing/out.json"], "-o/--output must be in an existing folder, but 'missing' "
         "does not exist (for 'missing/out.json'; funicular does not create folders)"),
    ],
)  # fmt: skip
def test_a_bad_output_is_refused_before_optimising(folder, capsys, options, message):
    (folder / "fig.png").mkdir()
    names = _names(folder)
    assert main(["optimize", "m.json", "--goals", "goals.json", *options]) == 2
    out, err = capsys.readouterr()
    assert err == f"funicular: error: {message}\n"
    assert out == ""  # the optimisation never started
    assert _names(folder) == names


def test_a_figure_that_fails_takes_the_result_with_it(folder, capsys, monkeypatch):
    import funicular.plots.figures

    def broken(fig, base):
        raise OSError(28, "No space left on device", str(base))

    monkeypatch.setattr(funicular.plots.figures, "save", broken)
    argv = ["optimize", "m.json", "--goals", "goals.json", "-o", "out.json", "--figure", "fig"]
    assert main(argv) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert _names(folder) == ["goals.json", "m.json"]  # no result, no hidden folder


def test_sigterm_while_the_figure_is_drawn_leaves_nothing(folder, capsys, monkeypatch):
    import funicular.plots.optimize

    real = funicular.plots.optimize.optimization_figure

    def drawn_then_terminated(*args, **kwargs):
        fig = real(*args, **kwargs)
        os.kill(os.getpid(), signal.SIGTERM)  # the handler main installed raises here
        return fig

    monkeypatch.setattr(funicular.plots.optimize, "optimization_figure", drawn_then_terminated)
    argv = ["optimize", "m.json", "--goals", "goals.json", "-o", "out.json", "--figure", "fig"]
    assert main(argv) == 143
    assert capsys.readouterr().err.endswith("funicular: terminated\n")
    assert _names(folder) == ["goals.json", "m.json"]


def test_every_output_is_written_together_when_all_goes_well(folder, capsys):
    argv = ["optimize", "m.json", "--goals", "goals.json", "-o", "out.json", "--figure", "fig"]
    assert main(argv) in (0, 1)
    out = capsys.readouterr().out
    assert "wrote out.json\nwrote fig.png, fig.svg\n" in out
    assert _names(folder) == ["fig.png", "fig.svg", "goals.json", "m.json", "out.json"]
    assert main(argv) in (0, 1)  # and again, over its own outputs
    assert json.loads((folder / "out.json").read_text())["format"] == "funicular-result"


def test_import_checks_its_output_suffix_before_reading(folder, capsys):
    (folder / "d.obj").write_text("v 0 0 0\nv 1 0 -1\nl 1 2\n")
    before = (folder / "d.obj").read_bytes()
    assert main(["import", "d.obj", "-o", "d.obj"]) == 2
    assert capsys.readouterr().err == (
        "funicular: error: -o/--output must end in .json, got 'd.obj'\n"
    )
    assert (folder / "d.obj").read_bytes() == before
