"""`funicular examples`, `example` and `run`: listings, model files, results and figures."""

from __future__ import annotations

import json

import numpy as np
import pytest

from funicular.analysis import particles_residuals
from funicular.cli import main
from funicular.examples import EXAMPLES, build
from funicular.io.model_file import read_model
from funicular.io.result import read_result

PNG = b"\x89PNG\r\n\x1a\n"


def _figure_ok(path):
    data = path.read_bytes()
    if path.suffix == ".png":
        assert data.startswith(PNG) and len(data) > 10_000, path
    else:
        assert b"<svg" in data[:2000] and len(data) > 10_000, path


def test_examples_lists_every_example_on_one_line(capsys):
    assert main(["examples"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in lines] == list(EXAMPLES)


def test_example_writes_the_model_with_converted_parameters(tmp_path, capsys):
    out = tmp_path / "m.json"
    code = main(
        ["example", "gridshell", "--n", "12", "--stiffness=30", "--supports", "[[0, 0], [0, 11],"
         " [11, 0], [11, 11], [5, 6]]", "-o", str(out)]
    )  # fmt: skip
    assert code == 0
    assert "wrote" in capsys.readouterr().out
    model = read_model(out)
    expected = build("gridshell", n=12, stiffness=30.0, supports=[(0, 0), (0, 11), (11, 0),
                                                                   (11, 11), (5, 6)])  # fmt: skip
    assert np.array_equal(model.positions, expected.positions)
    assert np.array_equal(model.fixed, expected.fixed)
    assert np.allclose(model.springs_k, 30.0)
    assert main(["example", "cathedral", "--towers", "yes", "--bays", "2", "-o", str(out)]) == 0
    assert read_model(out).n_particles == build("cathedral", towers=True, bays=2).n_particles


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["example", "grid-25", "--stiffness", "soft"], "--stiffness expects a number, got 'soft'"),
        (["example", "grid-25", "--n", "2.5"], "--n expects an integer, got '2.5'"),
        (["example", "grid-25", "--k", "3"], "example 'grid-25' has no parameter --k; its param"),
        (["example", "cone-dome", "--shape", "egg"], "--shape expects one of 'dome', 'cone'"),
        (["example", "cathedral", "--towers", "2"], "--towers expects true or false, got '2'"),
        (["example", "grid-25", "--supports", "[[0,"], "--supports expects a JSON list"),
        (["example", "grid-25", "--inset"], "--inset needs a value"),
        (["example", "nope"], "unknown example 'nope'; the examples are: chain-40"),
        (["run", "three-bar", "--tolerance", "-1"], "--tolerance must be a finite number > 0"),
        # a builder's own arithmetic must not overflow before the model's check names it
        (["example", "three-bar", "--height", "1e300"], "the model's extent = 1e+300 is too"),
        (["example", "chains", "--span", "1e300"], "the model's extent = 1e+300 is too"),
    ],
)
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_bad_parameters_exit_2_naming_the_problem(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv + ["-o", str(tmp_path / "out.json")]) == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written


def test_run_three_bar_writes_results_standing_form_and_both_variants(tmp_path, capsys):
    out = tmp_path / "tb"
    assert main(["run", "three-bar", "-o", str(out), "--plot-convergence"]) == 0
    text = capsys.readouterr().out
    assert (
        "converged" in text and "bar forces, as given: BC +4.2194, CD +5.4846, AD +1.7986" in text
    )
    assert "self-stress): BC +13.09" in text and "CD -7.345" in text
    for name in ("form", "three-bar", "convergence", "force-polygon"):
        for ext in ("png", "svg"):
            _figure_ok(out / f"{name}.{ext}")
    model, positions, doc = read_result(out / "result.json")
    assert doc["converged"] is True
    up, up_positions, up_doc = read_result(out / "standing.json")
    # the standing model is in equilibrium at the inverted form, with every force negated
    assert np.abs(particles_residuals(up, up_positions)).max() < 1e-8
    hanging = [s["force"] for s in doc["springs"]]
    standing = [s["force"] for s in up_doc["springs"]]
    assert standing == pytest.approx([-f for f in hanging], rel=1e-9)
    assert up_positions[0, 2] == pytest.approx(6.0 - positions[0, 2], abs=1e-12)


def test_run_grid25_writes_the_shell_contours(tmp_path):
    out = tmp_path / "g"
    assert main(["run", "grid-25", "--stiffness", "100", "-o", str(out)]) == 0
    for name in ("form", "shell"):
        _figure_ok(out / f"{name}.png")
    doc = json.loads((out / "result.json").read_text())
    states = [s["state"] for s in doc["springs"]]
    assert states.count("compression") == 8


def test_run_catenary_and_chain40_write_their_paper_figures(tmp_path, capsys):
    assert main(["run", "catenary-7", "-o", str(tmp_path / "c")]) == 0
    assert "mass 4: -0.82519 = -0.81666 -0.00853" in capsys.readouterr().out
    _figure_ok(tmp_path / "c" / "catenary.png")
    assert main(["run", "chain-40", "-o", str(tmp_path / "s")]) == 0
    _figure_ok(tmp_path / "s" / "snapshots.png")
    _figure_ok(tmp_path / "s" / "snapshots.svg")


def test_run_a_model_file_that_does_not_converge_exits_1_and_marks_it(tmp_path):
    model_file = tmp_path / "chains.json"
    assert main(["example", "chains", "-o", str(model_file)]) == 0
    out = tmp_path / "r"
    assert main(["run", str(model_file), "-o", str(out), "--max-iterations", "2"]) == 1
    assert json.loads((out / "result.json").read_text())["converged"] is False
    assert json.loads((out / "standing.json").read_text())["hanging_converged"] is False
    assert (out / "form.png").stat().st_size > 0
