"""The OpenSees export carries rigid links as stiff corotational trusses.

Each link becomes a truss of E = 1e8 × the peak force holding its force at the exported
form as an initial strain; OpenSees, run on the script, must find the exported form in
equilibrium (no displacement to round-off) with funicular's forces, links included, in
the hanging and the standing form alike. A model with shell hinges is refused by name.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

MODEL = {
    "format": "funicular-model",
    "version": 1,
    "name": "springs and links",
    "particles": [
        {"position": [0, 0, 0], "fixed": True},
        {"position": [1, 0, 0]},
        {"position": [2, 0, 0]},
        {"position": [3, 0, 0]},
        {"position": [4, 0, 0], "fixed": True},
    ],
    "springs": [{"ends": [0, 1], "stiffness": 500}, {"ends": [3, 4], "stiffness": 500}],
    "rigid_links": [{"ends": [1, 2], "length": 1.3}, {"ends": [2, 3], "length": 1.3}],
}


def _funicular(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "funicular", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("standing", [False, True])
def test_opensees_finds_the_exported_form_in_equilibrium_with_the_link_forces(tmp_path, standing):
    model, result, script = tmp_path / "m.json", tmp_path / "r.json", tmp_path / "ops.py"
    model.write_text(json.dumps(MODEL))
    assert _funicular("solve", str(model), "-o", str(result)).returncode == 0
    flags = ["--standing"] if standing else []
    run = _funicular("export", str(result), "-o", str(script), *flags)
    assert run.returncode == 0, run.stderr
    out = tmp_path / "ops.json"
    ran = subprocess.run(
        [sys.executable, str(script), "--json", str(out)], capture_output=True, text=True
    )
    assert ran.returncode == 0, ran.stdout + ran.stderr
    got = json.loads(out.read_text())
    expected = json.loads(result.read_text())
    forces = [s["force"] for s in expected["springs"]] + [
        link["force"] for link in expected["rigid_links"]
    ]
    sign = -1.0 if standing else 1.0
    assert len(got["forces"]) == 4
    for a, b in zip(got["forces"], forces, strict=True):
        assert a == pytest.approx(sign * b, rel=1e-9, abs=1e-9)
    largest = max(sum(c * c for c in u) ** 0.5 for u in got["displacements"])
    assert largest < 1e-9 * 4.0


def test_a_model_with_hinges_is_refused_by_the_opensees_export(tmp_path):
    doc = dict(MODEL)
    doc["hinges"] = [{"particles": [1, 2, 0, 3], "stiffness": 1.0}]
    doc.pop("rigid_links")
    model = tmp_path / "h.json"
    model.write_text(json.dumps(doc))
    run = _funicular("export", str(model), "-o", str(tmp_path / "ops.py"))
    assert run.returncode == 2
    assert run.stderr.strip() == (
        "funicular: error: OpenSees export writes springs and rigid_link elements only and "
        "cannot carry the model's 1 'hinge' element(s): export DXF, 3dm, glTF, OBJ or COMPAS "
        "JSON instead"
    )
    assert not (tmp_path / "ops.py").exists()
