"""`funicular export` writes every format from a result or a model; `run --export` too."""

from __future__ import annotations

import json

import numpy as np
import pytest

from funicular.cli import main
from funicular.io.exporters import FORMATS
from funicular.io.importers import import_model
from funicular.io.result import read_result

pytest.importorskip("ezdxf", reason="the cad extra (ezdxf) is not installed")
pytest.importorskip("rhino3dm", reason="the cad extra (rhino3dm) is not installed")
pytest.importorskip("pygltflib", reason="the gltf extra (pygltflib) is not installed")


@pytest.fixture(scope="module")
def result_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("result")
    path = folder / "cathedral.json"
    assert main(["solve", "cathedral", "-o", str(path)]) == 0
    return path


@pytest.mark.parametrize("fmt", sorted(FORMATS))
def test_export_command_writes_each_format(fmt, result_file, tmp_path, capsys):
    target = tmp_path / f"out{FORMATS[fmt].suffix}"
    assert main(["export", str(result_file), "--format", fmt, "-o", str(target)]) == 0
    assert f"wrote {target} ({fmt}, result)" in capsys.readouterr().out
    assert target.stat().st_size > 0
    expected = {target.name} | ({"out-particles.csv"} if fmt == "csv" else set())
    assert {p.name for p in tmp_path.iterdir()} == expected


def test_format_comes_from_the_suffix_and_standing_flips_the_form(result_file, tmp_path):
    model, x, _ = read_result(result_file)
    assert main(["export", str(result_file), "-o", str(tmp_path / "up.dxf"), "--standing"]) == 0
    up = import_model(tmp_path / "up.dxf")
    z_ref = x[model.fixed[:, 2], 2].mean()
    assert up.positions[:, 2].max() == pytest.approx(2 * z_ref - x[:, 2].min(), abs=1e-9)


def test_a_model_file_exports_its_drawn_positions(tmp_path):
    model_path = tmp_path / "m.json"
    assert main(["example", "three-bar", "-o", str(model_path)]) == 0
    assert main(["export", str(model_path), "-o", str(tmp_path / "m.obj")]) == 0
    text = (tmp_path / "m.obj").read_text().splitlines()
    drawn = json.loads(model_path.read_text())["particles"]
    vs = [list(map(float, line.split()[1:])) for line in text if line.startswith("v ")]
    np.testing.assert_array_equal(vs, [p["position"] for p in drawn])


def test_run_exports_beside_its_results(tmp_path, capsys):
    out = tmp_path / "run"
    code = main(
        ["run", "three-bar", "-o", str(out), "--no-figures", "--export", "dxf,compas,opensees"]
    )
    assert code == 0
    names = {p.name for p in out.iterdir()}
    assert {"result.dxf", "result-compas.json", "result.py"} <= names
    assert {"standing.dxf", "standing-compas.json", "standing.py"} <= names


def test_run_with_an_unknown_export_format_writes_nothing(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", "three-bar", "-o", str(out), "--export", "dxf,stl"]) == 2
    assert "unknown export format 'stl'" in capsys.readouterr().err
    assert not out.exists()
