"""`funicular solve`: exit codes, summary and the result file contract."""

import json
import subprocess
import sys

import numpy as np

from funicular import solve
from funicular.examples import chain, grid
from funicular.io.model_file import model_document, write_model
from funicular.io.result import read_result


def run(*args):
    return subprocess.run(
        [sys.executable, "-m", "funicular", *args], capture_output=True, text=True
    )


def test_solve_writes_the_result_file_in_the_model_order(tmp_path):
    model = grid(6, inset=1, stiffness=1e3)
    write_model(tmp_path / "m.json", model)
    proc = run("solve", str(tmp_path / "m.json"), "-o", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.splitlines()[:2]
    assert first.startswith("as drawn, network: indeterminate (spatial; b = 60, j = 36")
    assert second.startswith("warning:") and "inextensional mechanism" in second
    assert "\nconverged: converged\n" in proc.stdout
    assert "reactions total" in proc.stdout
    assert proc.stderr == ""  # no progress display when piped
    doc = json.loads((tmp_path / "r.json").read_text())
    assert doc["format"] == "funicular-result" and doc["version"] == 1
    library = solve(model)  # the command reports the library's own solve of the file
    assert doc["converged"] is True and doc["iterations"] == library.iterations
    assert doc["relative_residual"] <= 1e-9
    assert len(doc["particles"]) == 36 and len(doc["springs"]) == 60
    assert set(doc["particles"][0]) >= {"position", "reaction"}
    assert set(doc["springs"][0]) >= {"force", "length", "state"}
    assert {s["state"] for s in doc["springs"]} <= {"tension", "compression", "slack"}
    again, positions, _ = read_result(tmp_path / "r.json")
    assert model_document(again) == model_document(model)
    assert positions.shape == (36, 3)
    assert np.array_equal(positions, library.positions)


def test_a_model_that_does_not_converge_exits_1_and_marks_the_result(tmp_path):
    write_model(tmp_path / "m.json", chain(30, stiffness=1e4))
    proc = run(
        "solve", str(tmp_path / "m.json"), "-o", str(tmp_path / "r.json"), "--max-iterations", "2"
    )
    assert proc.returncode == 1
    assert "\nNOT converged: not converged within 2 iterations\n" in proc.stdout
    assert json.loads((tmp_path / "r.json").read_text())["converged"] is False


def test_solve_accepts_a_built_in_example_name(tmp_path):
    proc = run("solve", "grid-25", "-o", str(tmp_path / "r.json"))
    assert proc.returncode == 0, proc.stderr
    assert len(json.loads((tmp_path / "r.json").read_text())["particles"]) == 676


def test_unknown_targets_exit_2(tmp_path):
    proc = run("solve", "no-such-example")
    assert proc.returncode == 2
    assert "is neither a model file nor an example" in proc.stderr
