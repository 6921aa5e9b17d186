"""Every exporter writes a model's strings (name, units, group names) as data.

A hostile model file (quotes that end a Python string, newlines that start an
OBJ or DXF record, control characters, line separators) must produce files
that hold exactly the records a harmless model gives, that their own readers
(and openseespy) read, and in which nothing the strings say is executed.
"""

from __future__ import annotations

import ast
import csv
import json
import subprocess
import sys

import numpy as np
import pytest

from funicular import Model, solve
from funicular.cli import main
from funicular.errors import ModelError
from funicular.io.exporters import FORMATS, export
from funicular.io.model_file import model_document, model_from_document, read_model, write_model
from funicular.io.result import read_result, write_result

ezdxf = pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")
rhino3dm = pytest.importorskip("rhino3dm", reason="the cad extra (rhino3dm) is not installed")
pygltflib = pytest.importorskip("pygltflib", reason="the gltf extra is not installed")
pytest.importorskip("openseespy", reason="openseespy is not installed")

INJECT = '__import__("os").system("echo owned > pwned.txt")'
HOSTILE_NAME = (
    f"x\"\"\"; {INJECT}; \"\"\"'''; {INJECT}; ''' # \n{INJECT}\r\x00\x0b\x0c\x1c\x85\u2028\u2029"
    "\\N{oops} \\x \\u12 ends with a backslash \\"
)
HOSTILE_UNITS = {
    "length": 'm\nv 9 9 9\nl 1 2\n"""\n' + INJECT + '\n"""',
    "force": "kN = 5 %20 #\n  0\nLINE\n  8\nevil",
    "mass": "t\x00\u2029'''",
    'time"""\n' + INJECT: "s",
}
HOSTILE_GROUPS = [
    "ribs\n  0\nPOINT\n 10\n5.0\n 20\n5.0\n 30\n5.0",
    '=HYPERLINK("http://evil.example")' + "g" * 300,
    "",
    "\u2028o hacked\nv 1 1 1",
]


def _net(name: str, units: dict[str, str], groups: list[str]) -> Model:
    """Four supported corners, a free centre, a faced quad net (so every path is written)."""
    positions = [[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0], [1, 1, 0]]
    fixed = [True, True, True, True, False]
    return Model(
        positions=positions,
        masses=[0, 0, 0, 0, 1.0],
        fixed=[[f] * 3 for f in fixed],
        springs_ends=[[0, 4], [1, 4], [2, 4], [3, 4]],
        springs_stiffness=[1e3] * 4,
        springs_rest_lengths=[1.2] * 4,
        springs_groups=groups,
        faces=[(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)],
        name=name,
        units=units,
    )


@pytest.fixture(scope="module")
def forms():
    hostile = _net(HOSTILE_NAME, HOSTILE_UNITS, HOSTILE_GROUPS)
    benign = _net("net", {"length": "m", "force": "kN", "mass": "t", "time": "s"}, ["a"] * 4)
    return hostile, benign, solve(hostile).positions


def _export(fmt: str, model: Model, x: np.ndarray, folder, stem: str):
    folder.mkdir(exist_ok=True)
    return export(fmt, folder / f"{stem}{FORMATS[fmt].suffix}", model, x)


def test_the_opensees_script_runs_and_executes_nothing_from_the_model(forms, tmp_path):
    hostile, benign, x = forms
    (path,) = _export("opensees", hostile, x, tmp_path, 'run"""me')
    out = subprocess.run(
        [sys.executable, path.name, "--json", "out.json"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert "analysis converged" in out.stdout
    assert not (tmp_path / "pwned.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json", path.name]
    # the script's statements are those of a harmless model's script: nothing was injected
    (plain,) = _export("opensees", benign, x, tmp_path / "plain", "plain")
    tree, plain_tree = ast.parse(path.read_text()), ast.parse(plain.read_text())
    kinds = [type(node).__name__ for node in ast.walk(tree)]
    assert kinds == [type(node).__name__ for node in ast.walk(plain_tree)]
    docstring = ast.get_docstring(tree)
    assert 'x"""; __import__("os").system(' in docstring
    assert "Units: length m v 9 9 9 l 1 2" in docstring


def test_obj_holds_only_its_records_and_reads_the_units_back(forms, tmp_path):
    hostile, _, x = forms
    (path,) = _export("obj", hostile, x, tmp_path, "net")
    lines = path.read_text(encoding="utf-8").split("\n")
    assert lines[-1] == ""
    tags = [line.split(" ", 1)[0] for line in lines[:-1]]
    assert set(tags) <= {"#", "o", "v", "g", "l", "f", "p"}
    assert tags.count("v") == 5 and tags.count("l") == 4 and tags.count("f") == 4
    assert tags.count("o") == 1 and tags.count("p") == 4 and tags.count("#") == 2
    assert len(path.read_text(encoding="utf-8").splitlines()) == len(lines) - 1
    from funicular.io.obj import read

    drawing = read(path)
    assert drawing.units == HOSTILE_UNITS
    assert len(drawing.vertices) == 5 and len(drawing.lines) == 4


def test_dxf_is_well_formed_with_every_string_on_one_line(forms, tmp_path):
    hostile, benign, x = forms
    (path,) = _export("dxf", hostile, x, tmp_path, "net")
    (plain,) = _export("dxf", benign, x, tmp_path / "plain", "net")
    doc, plain_doc = ezdxf.readfile(path), ezdxf.readfile(plain)
    kinds = sorted(e.dxftype() for e in doc.modelspace())
    assert kinds == sorted(e.dxftype() for e in plain_doc.modelspace())
    assert kinds.count("LINE") == 4 and kinds.count("POINT") == 4
    from funicular.io.dxf import xdata_dict

    groups = []
    for line in doc.modelspace().query("LINE"):
        for tag in line.get_xdata("FUNICULAR"):
            if tag.code == 1000:
                assert "\n" not in tag.value and "\r" not in tag.value
                assert len(tag.value.encode("utf-8")) <= 255
        groups.append(xdata_dict(line).get("group", ""))
    assert groups[0] == HOSTILE_GROUPS[0].replace("\n", " ")
    assert groups[1].startswith('=HYPERLINK("http://evil.example")ggg')
    assert len(groups[1]) == 255
    (text,) = doc.modelspace().query("TEXT")
    assert "\n" not in text.dxf.text and 'x"""; __import__' in text.dxf.text


def test_rhino_3dm_keeps_its_objects(forms, tmp_path):
    hostile, _, x = forms
    (path,) = _export("3dm", hostile, x, tmp_path, "net")
    f = rhino3dm.File3dm.Read(str(path))
    assert len(f.Objects) == 4 + 4 + 1  # springs, supports, the mesh
    assert 'x"""; __import__' in f.ApplicationDetails


@pytest.mark.parametrize("fmt", ["gltf", "glb"])
def test_gltf_keeps_the_strings_exactly_as_json_data(forms, tmp_path, fmt):
    hostile, _, x = forms
    (path,) = _export(fmt, hostile, x, tmp_path, "net")
    doc = pygltflib.GLTF2().load(str(path))
    assert doc.nodes[0].name == HOSTILE_NAME
    assert doc.nodes[0].extras["funicular"]["units"] == HOSTILE_UNITS
    assert len(doc.nodes) == 1 and len(doc.meshes) == 1


def test_csv_tables_have_one_header_line_each(forms, tmp_path):
    hostile, _, x = forms
    springs, particles = _export("csv", hostile, x, tmp_path, "net")
    for path, rows in ((springs, 4), (particles, 5)):
        text = path.read_text(encoding="utf-8")
        assert len(text.splitlines()) == rows + 1
        table = list(csv.reader(text.splitlines()))
        assert all(len(row) == len(table[0]) for row in table)
        assert all(not cell.startswith(("=", "+", "@")) for cell in table[0])
    header = next(csv.reader(springs.read_text(encoding="utf-8").splitlines()))
    assert header[3] == 'length [m v 9 9 9 l 1 2 """ ' + INJECT + ' """]'


def test_compas_json_keeps_the_strings_exactly(forms, tmp_path):
    hostile, _, x = forms
    (path,) = _export("compas", hostile, x, tmp_path, "net")
    doc = json.loads(path.read_text(encoding="utf-8"))
    attributes = doc["data"]["attributes"]
    assert attributes["name"] == HOSTILE_NAME and attributes["units"] == HOSTILE_UNITS
    edges = [a for targets in doc["data"]["edge"].values() for a in targets.values()]
    groups = [e.get("group", "") for e in edges]
    assert sorted(groups) == sorted(HOSTILE_GROUPS)


def test_model_and_result_files_keep_the_strings_exactly(forms, tmp_path):
    hostile, _, x = forms
    write_model(tmp_path / "m.json", hostile)
    back = read_model(tmp_path / "m.json")
    assert back.name == HOSTILE_NAME and back.units == HOSTILE_UNITS
    assert back.springs_groups.tolist() == HOSTILE_GROUPS
    result = solve(hostile)
    write_result(tmp_path / "r.json", hostile, result)
    model, positions, _ = read_result(tmp_path / "r.json")
    assert model.name == HOSTILE_NAME
    np.testing.assert_array_equal(positions, x)


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_the_export_command_writes_every_format_of_a_hostile_model(forms, tmp_path, fmt):
    hostile, _, _ = forms
    write_model(tmp_path / "m.json", hostile)
    target = tmp_path / f"out{FORMATS[fmt].suffix}"
    assert main(["export", str(tmp_path / "m.json"), "--format", fmt, "-o", str(target)]) == 0
    assert target.stat().st_size > 0
    assert not (tmp_path / "pwned.txt").exists()


@pytest.mark.parametrize(
    ("where", "message"),
    [
        ("name", "'name' must be valid Unicode text, got '\\ud800'"),
        ("group", "spring 1: 'group' must be valid Unicode text, got '\\ud800'"),
        ("unit", "'units' 'force' must be valid Unicode text, got '\\ud800'"),
    ],
)
def test_a_string_no_file_can_hold_is_refused_when_the_model_is_read(forms, where, message):
    doc = model_document(forms[1])
    if where == "name":
        doc["name"] = "\ud800"
    elif where == "group":
        doc["springs"][1]["group"] = "\ud800"
    else:
        doc["units"]["force"] = "\ud800"
    with pytest.raises(ModelError) as info:
        model_from_document(doc)
    assert str(info.value) == message


def test_run_export_writes_scripts_that_execute_nothing_from_the_model(forms, tmp_path):
    hostile, _, _ = forms
    write_model(tmp_path / "m.json", hostile)
    out = tmp_path / "run"
    argv = ["run", str(tmp_path / "m.json"), "-o", str(out), "--no-figures"]
    assert main([*argv, "--export", "opensees,obj"]) == 0
    for script in ("result.py", "standing.py"):
        run = subprocess.run(
            [sys.executable, script], cwd=out, capture_output=True, text=True, timeout=120
        )
        assert run.returncode == 0, run.stderr
    assert not (out / "pwned.txt").exists() and not (tmp_path / "pwned.txt").exists()
    assert all(line[:1] in "#ovglfp" for line in (out / "result.obj").read_text().splitlines())
