"""``funicular optimize``: report, result file contract, exit codes 0 / 1 / 2."""

import json

import numpy as np
import pytest

from funicular import solve
from funicular.cli import main
from funicular.io.result import read_result

GOALS = {
    "format": "funicular-goals",
    "version": 1,
    "parameters": [{"kind": "force_density", "springs": "all", "min": 0.1}],
    "goals": [{"kind": "force", "springs": {"group": "boundary"}, "target": 20.0}],
}


def write(path, doc):
    path.write_text(json.dumps(doc))
    return str(path)


def test_converged_run_writes_the_optimised_form(tmp_path, capsys):
    goals = write(tmp_path / "goals.json", GOALS)
    out = tmp_path / "result.json"
    code = main(["optimize", "cable-net", "--goals", goals, "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    assert "converged:" in text and "goal 1 (force, 40 items): worst error" in text
    assert "parameters at their bounds:" in text and f"wrote {out}" in text
    model, positions, doc = read_result(out)
    block = doc["optimization"]
    assert block["converged"] is True and block["loss"] < 1e-6 * block["loss_initial"]
    assert block["iterations"] > 0 and block["evaluations"] >= block["iterations"]
    assert len(block["parameters"][0]["values"]) == model.n_springs
    boundary = model.springs_groups == "boundary"
    forces = np.array([s["force"] for s in doc["springs"]])
    assert np.abs(forces[boundary] - 20.0).max() < 1e-3
    # the embedded model is the optimised one: solving it reproduces the form
    again = solve(model)
    assert np.abs(again.positions - positions).max() < 1e-9


def test_stopped_without_converging_is_written_and_marked(tmp_path, capsys):
    goals = write(tmp_path / "goals.json", GOALS)
    out = tmp_path / "result.json"
    code = main(["optimize", "cable-net", "--goals", goals, "-o", str(out),
                 "--max-iterations", "2", "--json"])  # fmt: skip
    report = json.loads(capsys.readouterr().out)
    assert code == 1
    assert report["converged"] is False and report["iterations"] <= 2
    assert json.loads(out.read_text())["optimization"]["converged"] is False


@pytest.mark.parametrize(
    "change, message",
    [
        ({"goals": [{"kind": "force", "springs": [999], "target": 1.0}]},
         "goal 1 (force): spring 999 is out of range (the model has 220 springs)"),
        ({"parameters": [{"kind": "rest_length", "springs": "all"}]},
         "parameter 1 (rest_length): spring 0 is a force-density spring"),
        ({"parameters": [{"kind": "force_density", "springs": "all", "min": 2, "max": 1}]},
         "parameter 1 (force_density): min 2 > max 1"),
    ],
)  # fmt: skip
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, change, message):
    goals = write(tmp_path / "goals.json", {**GOALS, **change})
    out = tmp_path / "result.json"
    code = main(["optimize", "cable-net", "--goals", goals, "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.startswith("funicular: error: ")
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["goals.json"]
