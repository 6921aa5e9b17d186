"""The OpenSees export, run in openseespy (an independent FE program), agrees with our equilibrium.

With the nodes at the found form and each rest length carried as an initial
strain, the structure stays put under the exported loads and OpenSees'
element forces equal ours; started from the unloaded geometry of the
three-bar model, OpenSees reaches our equilibrium.
"""

from __future__ import annotations

import runpy
import subprocess
import sys

import numpy as np
import pytest

from funicular import solve
from funicular.analysis import springs_forces
from funicular.examples import build, chain
from funicular.io.exporters import export

pytest.importorskip("openseespy.opensees", reason="the fe extra (openseespy) is not installed")


def _run_script(path, steps=1):
    namespace = runpy.run_path(str(path), run_name="exported_opensees_model")
    namespace["build"]()
    ok = namespace["analyze"](steps)
    return ok, namespace["results"](), namespace


def _span(x):
    return float(np.ptp(x, axis=0).max())


FORMS = ["grid-25", "gridshell", "cathedral", "chain"]


@pytest.mark.parametrize("name", FORMS)
def test_found_form_stays_put_and_forces_match(name, tmp_path):
    model = chain(12, rest_length=0.9) if name == "chain" else build(name)
    result = solve(model, tolerance=1e-12)
    assert result.converged
    path = tmp_path / "model.py"
    export("opensees", path, model, result.positions)
    ok, out, _ = _run_script(path)
    assert ok == 0
    u = np.array(out["displacements"])
    assert np.linalg.norm(u, axis=1).max() < 1e-6 * _span(result.positions)
    ours = springs_forces(model, result.positions)
    theirs = np.array(out["forces"])
    np.testing.assert_allclose(theirs, ours, rtol=1e-6, atol=1e-9 * np.abs(ours).max())


def test_three_bar_from_the_unloaded_geometry_reaches_our_equilibrium(tmp_path):
    model = build("three-bar")  # the paper's Figure 4: three bars to one loaded node
    result = solve(model)
    assert result.converged
    path = tmp_path / "three_bar.py"
    export("opensees", path, model)  # nodes at the drawn (unloaded) geometry
    ok, out, _ = _run_script(path, steps=10)
    assert ok == 0
    span = _span(model.positions)
    np.testing.assert_allclose(out["positions"], result.positions, rtol=0, atol=1e-10 * span)
    moved = np.linalg.norm(result.positions - model.positions, axis=1).max()
    assert moved > 1e-5 * span  # the load really deflects it: the check is not trivial
    np.testing.assert_allclose(out["forces"], result.forces, rtol=1e-6)


def test_standing_export_stays_put_in_compression(tmp_path):
    model = build("grid-25")
    result = solve(model, tolerance=1e-12)
    path = tmp_path / "standing.py"
    export("opensees", path, model, result.positions, standing=True)
    ok, out, _ = _run_script(path)
    assert ok == 0
    assert np.linalg.norm(out["displacements"], axis=1).max() < 1e-6 * _span(result.positions)
    ours = -springs_forces(model, result.positions)
    np.testing.assert_allclose(out["forces"], ours, rtol=1e-6, atol=1e-9 * np.abs(ours).max())
    assert (np.array(out["forces"]) < 0).all()


def test_the_script_runs_as_a_program_and_reports(tmp_path):
    model = chain(6, rest_length=1.5)
    result = solve(model)
    path = tmp_path / "chain.py"
    export("opensees", path, model, result.positions)
    out = tmp_path / "out.json"
    run = subprocess.run(
        [sys.executable, str(path), "--json", str(out)], capture_output=True, text=True, timeout=60
    )
    assert run.returncode == 0, run.stderr
    assert "analysis converged" in run.stdout
    assert out.is_file()
