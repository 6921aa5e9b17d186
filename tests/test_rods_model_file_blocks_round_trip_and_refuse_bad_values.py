"""Rods and joints travel in a model file's optional ``rods`` and ``joints`` blocks.

A model written with rods and joints reads back with the same sets (the same numbers)
and the same equilibrium; a file without the blocks reads as it always has; a bad value
in a block is refused naming the element, by the library (``ModelError``) and by the
command line (exit 2, one line, nothing written).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from funicular import ModelBuilder, solve
from funicular.elements import element_sets, with_elements
from funicular.elements.joints import joint
from funicular.elements.rods import add_rod
from funicular.elements.sections import rectangle
from funicular.errors import ModelError
from funicular.io.model_file import model_document, read_model, write_model


def crossed_laths():
    """Two laths crossing at a scissor joint, one clamped, one loaded."""
    lath = rectangle(E=1e4, G=4e3, b=0.05, h=0.01)
    b = ModelBuilder()
    a = add_rod(
        b, [[0, 0, 0], [0.5, 0, 0], [1, 0, 0]], section=lath, start="clamped", normal=[0, 0, 1]
    )
    r = add_rod(
        b,
        [[1, -0.5, 0], [1, 0, 0], [1, 0.5, 0]],
        section=lath,
        shared={1: int(a.nodes[-1])},
        normal=[0, 0, 1],
    )
    b.fix(int(r.nodes[0]), "x")
    b.fix(int(r.nodes[-1]), "x")
    b.add_load(int(r.nodes[-1]), [0, 0, -1e-4])
    return with_elements(b.build(), a, r, joint(a, 2, r, 1, "scissor"))


def test_a_model_with_rods_and_joints_reads_back_the_same(tmp_path):
    model = crossed_laths()
    path = tmp_path / "laths.json"
    write_model(path, model)
    again = read_model(path)
    assert [(s.kind, len(s)) for s in element_sets(again)] == [
        ("spring", 4),
        ("rod", 3),
        ("joint", 1),
    ]
    assert model_document(again) == model_document(model)
    first, second = solve(model), solve(again)
    assert first.converged and second.converged
    # one rod set where there were two: the same sums, in another order
    np.testing.assert_allclose(second.positions, first.positions, rtol=0, atol=1e-12)


def test_a_file_without_the_blocks_reads_as_before(tmp_path):
    b = ModelBuilder()
    b.add_particle([0, 0, 0], mass=0.0, fixed=True)
    b.add_particle([1, 0, 0])
    b.add_spring(0, 1, stiffness=10.0)
    doc = model_document(b.build())
    assert "rods" not in doc and "joints" not in doc
    path = tmp_path / "plain.json"
    path.write_text(json.dumps(doc))
    assert [s.kind for s in element_sets(read_model(path))] == ["spring"]


def solve_command(path, out) -> subprocess.CompletedProcess:
    """``funicular solve path -o out`` as a user runs it."""
    return subprocess.run(
        [sys.executable, "-m", "funicular", "solve", str(path), "-o", str(out)],
        capture_output=True,
        text=True,
        env=os.environ,
        timeout=300,
    )


def spoiled(tmp_path, block: str, j: int, key: str, value):
    doc = model_document(crossed_laths())
    doc[block][j][key] = value
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    return path


@pytest.mark.parametrize(
    ("block", "j", "key", "value", "message"),
    [
        ("rods", 1, "EI", [1.0, -2.0], "rod element 1: EI must be >= 0, got [1.0, -2.0]"),
        ("rods", 2, "length", "long", "rod element 2: 'length' must be a number, got 'long'"),
        (
            "rods",
            0,
            "particles",
            [0, 1, 2],
            "rod element 0: 'particles' must be 5 particle indices",
        ),
        (
            "rods",
            2,
            "particles",
            [0, 1, 2, 3, 99],
            "element set 'rod': element 2 names particle 99, which does not exist "
            "(the model has 11 particles)",
        ),
        (
            "joints",
            0,
            "kind",
            "glued",
            "joint 0: kind must be one of rigid, scissor, spring, got 'glued'",
        ),
        ("joints", 0, "turn", -1.0, "joint 0: turn stiffness must be >= 0, got -1.0"),
    ],
)
def test_a_bad_value_is_refused_naming_the_element(tmp_path, block, j, key, value, message):
    path = spoiled(tmp_path, block, j, key, value)
    with pytest.raises(ModelError) as error:
        read_model(path)
    assert str(error.value) == f"{path}: {message}"


def test_the_command_line_refuses_a_bad_rod_with_exit_2_and_writes_nothing(tmp_path):
    path = spoiled(tmp_path, "rods", 1, "GJ", -3.0)
    out = tmp_path / "result.json"
    run = solve_command(path, out)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines()[-1].endswith("rod element 1: GJ must be >= 0, got -3.0")
    assert "Traceback" not in run.stderr and len(run.stderr.strip().splitlines()) == 1
    assert not out.exists()


def test_the_solve_command_reports_each_rods_moments_torque_and_stress(tmp_path):
    model = crossed_laths()
    path, out = tmp_path / "laths.json", tmp_path / "result.json"
    write_model(path, model)
    run = solve_command(path, out)
    assert run.returncode == 0, run.stderr
    doc = json.loads(out.read_text())
    x = np.array([p["position"] for p in doc["particles"]])
    rods = [s for s in element_sets(model) if s.kind == "rod"]
    moments = np.vstack([r.moments(x) for r in rods])
    stresses = np.concatenate([r.stresses(x) for r in rods])
    np.testing.assert_allclose([r["moments"] for r in doc["rods"]], moments[:, :2], rtol=1e-12)
    np.testing.assert_allclose([r["torque"] for r in doc["rods"]], moments[:, 2], rtol=1e-12)
    np.testing.assert_allclose([r["stress"] for r in doc["rods"]], stresses, rtol=1e-12)
    joints = [s for s in element_sets(model) if s.kind == "joint"][0]
    assert [j["moment"] for j in doc["joints"]] == joints.moments(x).tolist()
    assert np.abs(moments).max() > 0  # the laths bend
