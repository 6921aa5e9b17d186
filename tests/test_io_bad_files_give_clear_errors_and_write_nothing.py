"""Bad drawings give a clear error and write nothing; exports never leave half a file."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from funicular.cli import main
from funicular.errors import ModelError
from funicular.examples import build, chain
from funicular.io.exporters import atomic_paths, export
from funicular.io.importers import Drawing, import_model, model_from_drawing

ezdxf = pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")


def _import_fails(tmp_path, capsys, name: str, content: str | bytes, message: str) -> None:
    path = tmp_path / name
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    out = tmp_path / "model.json"
    assert main(["import", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("funicular: error: ") and message in err, err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.mark.parametrize(
    "content, message",
    [
        ("v 0 0\n", "line 1: a vertex needs 3 coordinates, got 2"),
        (
            "v 0 0 0\nv 1 0 0\nl 1 3\n",
            "line 3: vertex 3 does not exist (2 vertices defined so far)",
        ),
        ("v 0 0 0\nv 1 0 0\n", "no lines ('l') or faces ('f') in the OBJ file"),
        ("v 0 0 0\nv 0 0 0\nl 1 2\n", "line 3 (l record) has zero length"),
        ("v 0 0 0\nv 1 x 0\nl 1 2\n", "line 2: vertex coordinates must be numbers"),
        ("", "no vertices ('v' records) in the OBJ file"),
    ],
)
def test_bad_obj(content, message, tmp_path, capsys):
    _import_fails(tmp_path, capsys, "bad.obj", content, message)


def test_truncated_dxf(tmp_path, capsys):
    export("dxf", tmp_path / "good.dxf", chain(4))
    text = (tmp_path / "good.dxf").read_text()
    (tmp_path / "good.dxf").unlink()
    _import_fails(tmp_path, capsys, "cut.dxf", text[: len(text) // 2], "not a readable DXF file")


def test_dxf_of_the_wrong_entity_kinds(tmp_path, capsys):
    doc = ezdxf.new()
    doc.modelspace().add_circle((0, 0), 1.0)
    doc.modelspace().add_circle((2, 0), 1.0)
    doc.saveas(tmp_path / "circles.dxf")
    content = (tmp_path / "circles.dxf").read_bytes()
    (tmp_path / "circles.dxf").unlink()
    _import_fails(
        tmp_path, capsys, "circles.dxf", content, "nothing to import in the model space (CIRCLE ×2)"
    )


def test_dxf_line_of_zero_length(tmp_path, capsys):
    doc = ezdxf.new()
    doc.modelspace().add_line((0, 0, 0), (1, 0, 0))
    doc.modelspace().add_line((1, 0, 0), (1, 0, 1e-9))
    doc.saveas(tmp_path / "z.dxf")
    content = (tmp_path / "z.dxf").read_bytes()
    (tmp_path / "z.dxf").unlink()
    _import_fails(tmp_path, capsys, "z.dxf", content, "on layer '0' has zero length")


def test_not_a_dxf_at_all(tmp_path, capsys):
    _import_fails(tmp_path, capsys, "noise.dxf", b"\x00\x01garbage" * 10, "not a readable DXF file")


@pytest.mark.parametrize(
    "doc, message",
    [
        (
            {"dtype": "compas.geometry/Point", "data": {}},
            "expected a COMPAS Graph or Mesh document",
        ),
        ({"dtype": "compas.datastructures/Graph", "data": {"node": {}}}, "has no nodes"),
        (
            {
                "dtype": "compas.datastructures/Graph",
                "data": {"node": {"0": {}}, "edge": {"0": {"7": {}}}},
            },
            "refers to node '7', which does not exist",
        ),
        (
            {"dtype": "compas.datastructures/Graph", "data": {"node": {"0": {"x": 1}}, "edge": {}}},
            "has no edges or faces",
        ),
    ],
)
def test_bad_compas_documents(doc, message, tmp_path, capsys):
    _import_fails(tmp_path, capsys, "bad.json", json.dumps(doc), message)


def test_truncated_compas_json(tmp_path, capsys):
    export("compas", tmp_path / "g.json", chain(3))
    text = (tmp_path / "g.json").read_text()
    (tmp_path / "g.json").unlink()
    _import_fails(tmp_path, capsys, "cut.json", text[:50], "is not valid JSON")


def test_support_point_away_from_the_lines():
    d = Drawing(
        vertices=np.array([[0, 0, 0], [1, 0, 0], [5, 5, 5.0]]),
        lines=[(0, 1)],
        support_marks=[2],
        marks_layers=["supports"],
    )
    with pytest.raises(ModelError, match=r"support point \[5.0, 5.0, 5.0\] is not at a line end"):
        model_from_drawing(d)


def test_unknown_import_format(tmp_path):
    (tmp_path / "x.stl").write_text("solid")
    with pytest.raises(ModelError, match="give fmt obj, dxf or compas"):
        import_model(tmp_path / "x.stl")


def test_an_error_while_writing_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "form.obj"
    target.write_text("the previous export\n")
    with pytest.raises(RuntimeError, match="disk full"):
        with atomic_paths(target) as (tmp,):
            tmp.write_text("half a fi")
            raise RuntimeError("disk full")
    assert target.read_text() == "the previous export\n"
    assert os.listdir(tmp_path) == ["form.obj"]


def test_a_failing_export_writes_nothing(tmp_path, capsys):
    model = build("grid-25")
    bad = np.full((model.n_particles, 3), np.nan)
    with pytest.raises(ModelError, match="positions to export must be finite numbers"):
        export("dxf", tmp_path / "x.dxf", model, bad)
    assert main(["export", "grid-25", "-o", str(tmp_path / "nowhere" / "x.dxf")]) == 2
    assert "nowhere' does not exist" in capsys.readouterr().err
    assert main(["export", "grid-25", "--format", "stl", "-o", str(tmp_path / "x.stl")]) == 2
    assert "unknown export format 'stl'" in capsys.readouterr().err
    assert os.listdir(tmp_path) == []
