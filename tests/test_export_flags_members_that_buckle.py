"""Exports carry the buckling check: members over utilisation 1 are flagged in every format."""

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import funicular
from funicular.examples import grid
from funicular.io.exporters import export
from funicular.io.result import write_result
from funicular.statics.buckling import buckling, parse_section

ezdxf = pytest.importorskip("ezdxf", reason="the DXF reader is the cad extra (ezdxf)")
rhino3dm = pytest.importorskip("rhino3dm", reason="the 3dm reader is the cad extra (rhino3dm)")
pygltflib = pytest.importorskip("pygltflib", reason="the glTF reader is the gltf extra")


@pytest.fixture(scope="module")
def checked():
    model = grid(6, inset=1, stiffness=1e4)
    result = funicular.solve(model)
    # a slender section: the most compressed members of the standing form buckle, not all
    report = buckling(model, result.positions, dict([parse_section("*=EI:3")]), standing=True)
    assert 0 < len(report.flagged) < model.n_springs
    return model, result, report


def test_csv_has_the_utilisation_of_every_checked_member(tmp_path, checked):
    model, result, report = checked
    export("csv", tmp_path / "s.csv", model, result.positions, utilisation=report.utilisation)
    with open(tmp_path / "s.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    values = [
        float(r["buckling_utilisation"]) if r["buckling_utilisation"] else np.nan for r in rows
    ]
    np.testing.assert_allclose(values, report.utilisation, rtol=1e-12)


def test_dxf_puts_the_buckling_members_on_their_own_layer(tmp_path, checked):
    model, result, report = checked
    export("dxf", tmp_path / "s.dxf", model, result.positions, utilisation=report.utilisation)
    doc = ezdxf.readfile(tmp_path / "s.dxf")
    lines = doc.modelspace().query("LINE")
    on_layer = sorted(i for i, line in enumerate(lines) if line.dxf.layer == "buckling")
    assert on_layer == sorted(int(s) for s in report.flagged)
    assert {line.dxf.layer for line in lines} <= {"tension", "compression", "slack", "buckling"}


def test_rhino_and_compas_carry_the_utilisation_and_gltf_colours_it(tmp_path, checked):
    model, result, report = checked
    u = report.utilisation
    export("3dm", tmp_path / "s.3dm", model, result.positions, utilisation=u)
    f = rhino3dm.File3dm.Read(str(tmp_path / "s.3dm"))
    layers = {i: f.Layers[i].Name for i in range(len(f.Layers))}
    springs = [o for o in f.Objects if o.Attributes.Name.startswith("spring ")]
    for o in springs:
        s = int(o.Attributes.GetUserString("index"))
        assert float(o.Attributes.GetUserString("buckling_utilisation")) == pytest.approx(u[s])
        assert (layers[o.Attributes.LayerIndex] == "buckling") == (u[s] > 1)
    export("compas", tmp_path / "s.json", model, result.positions, utilisation=u)
    text = (tmp_path / "s.json").read_text()
    json.loads(text)
    assert text.count('"buckling_utilisation"') == int(np.isfinite(u).sum())
    export("glb", tmp_path / "s.glb", model, result.positions, utilisation=u)
    glb = pygltflib.GLTF2().load(str(tmp_path / "s.glb"))
    primitive = glb.meshes[0].primitives[0]
    accessor = glb.accessors[primitive.attributes.COLOR_0]
    view = glb.bufferViews[accessor.bufferView]
    blob = glb.binary_blob()
    start = view.byteOffset + (accessor.byteOffset or 0)
    colours = np.frombuffer(blob[start : start + accessor.count * 16], np.float32).reshape(-1, 4)
    purple = np.all(np.abs(colours[::2] - [0.55, 0.0, 0.65, 1.0]) < 1e-6, axis=1)
    assert sorted(np.flatnonzero(purple).tolist()) == sorted(int(s) for s in report.flagged)


def test_export_command_checks_sections_and_reports_the_flagged(tmp_path, checked):
    model, result, report = checked
    write_result(tmp_path / "r.json", model, result)
    proc = subprocess.run(
        [sys.executable, "-m", "funicular", "export", str(tmp_path / "r.json"), "-o",
         str(tmp_path / "s.csv"), "--section", "*=EI:3"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith(f"buckling: {len(report.flagged)} member(s) over utilisation 1")
