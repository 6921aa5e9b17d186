"""A command writes all its outputs or none, and never creates a missing folder.

Every output is checked before any work (a bad ``--gif`` used to be found
after ``-o`` was already written), and the files are staged beside their
targets and renamed into place together, so an error or an interruption
while writing leaves the folder as it was.
"""

from __future__ import annotations

import json

import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.io.outputs import Outputs


@pytest.mark.parametrize("bad", [["--gif", "missing/x.gif"], ["--record", "missing/x.npz"]])
def test_simulate_with_one_bad_output_writes_none(tmp_path, monkeypatch, capsys, bad):
    monkeypatch.chdir(tmp_path)
    assert main(["simulate", "three-bar", "-o", "r.json", *bad]) == 2
    assert capsys.readouterr().out == ""  # refused before the run started
    assert list(tmp_path.iterdir()) == []


def test_a_writer_that_fails_takes_the_other_outputs_with_it(tmp_path, monkeypatch, capsys):
    import funicular.plots.animation

    def broken(path, model, frames, **kwargs):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(funicular.plots.animation, "render_animation", broken)
    argv = ["simulate", "three-bar", "-o", str(tmp_path / "r.json")]
    argv += ["--record", str(tmp_path / "r.npz"), "--gif", str(tmp_path / "r.gif")]
    assert main(argv) == 2
    assert capsys.readouterr().err.startswith("funicular: error: No space left on device: ")
    assert list(tmp_path.iterdir()) == []  # neither r.json nor r.npz, no hidden folder


def test_outputs_rename_only_after_every_file_is_written(tmp_path):
    (tmp_path / "a.json").write_text("old")
    outputs = Outputs()
    a = outputs.file(tmp_path / "a.json", "-o", suffixes=(".json",))
    b = outputs.file(tmp_path / "b.npz", "--record", suffixes=(".npz",))
    with pytest.raises(RuntimeError), outputs.writing() as staged:
        staged(a).write_text("new")
        assert (tmp_path / "a.json").read_text() == "old"  # still the old one while writing
        staged(b).write_bytes(b"x")
        raise RuntimeError("the last writer fails")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]
    assert (tmp_path / "a.json").read_text() == "old"
    with outputs.writing() as staged:
        staged(a).write_text("new")
        staged(b).write_bytes(b"x")
    assert outputs.written == [a, b]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.npz"]
    assert (tmp_path / "a.json").read_text() == "new"


def test_an_interruption_while_writing_leaves_no_temporary(tmp_path):
    outputs = Outputs()
    a = outputs.file(tmp_path / "a.json", "-o")
    with pytest.raises(KeyboardInterrupt), outputs.writing() as staged:
        staged(a).write_text("half")
        raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_a_folder_output_is_made_at_the_end_inside_an_existing_folder(tmp_path):
    outputs = Outputs()
    out = outputs.folder(tmp_path / "run", "-o")
    assert not out.exists()  # planning creates nothing
    with outputs.writing() as staged:
        (staged(out) / "result.json").write_text("{}")
        (staged(out) / "form.png").write_bytes(b"png")
    assert sorted(p.name for p in out.iterdir()) == ["form.png", "result.json"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    with pytest.raises(ModelError, match="^-o must be in an existing folder, but '.*missing'"):
        Outputs().folder(tmp_path / "missing" / "deep", "-o")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_the_same_file_for_two_options_is_refused(tmp_path):
    outputs = Outputs()
    outputs.file(tmp_path / "x.png", "--plot")
    with pytest.raises(ModelError, match=r"^--plot and --states name the same file '.*x\.png'$"):
        outputs.file(f"{tmp_path}/./x.png", "--states")


def test_run_rewrites_an_existing_folder_and_keeps_other_files(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    assert main(["run", "three-bar", "--no-figures", "-o", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt", "result.json", "standing.json"]
    assert json.loads((out / "result.json").read_text())["format"] == "funicular-result"
    assert f"wrote 2 files into {out}: result.json, standing.json" in capsys.readouterr().out
