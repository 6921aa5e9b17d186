"""Library errors name parameters (``fmt``); the command line words them as its options."""

from funicular import examples
from funicular.cli import main
from funicular.io.model_file import write_model


def test_import_without_a_known_suffix_asks_for_the_format_option(tmp_path, capsys):
    drawing = tmp_path / "net.txt"
    drawing.write_text("v 0 0 0\n")
    assert main(["import", str(drawing), "-o", str(tmp_path / "m.json")]) == 2
    err = capsys.readouterr().err
    assert f"cannot import {str(drawing)!r}: give --format obj, dxf or compas" in err
    assert "fmt" not in err
    assert not (tmp_path / "m.json").exists()


def test_export_without_a_known_suffix_asks_for_the_format_option(tmp_path, capsys):
    model = tmp_path / "m.json"
    write_model(model, examples.build("chain-40"))
    assert main(["export", str(model), "-o", str(tmp_path / "x.zzz")]) == 2
    err = capsys.readouterr().err
    assert "cannot tell the export format from" in err and "give --format (" in err
    assert not (tmp_path / "x.zzz").exists()
