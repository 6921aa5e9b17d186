"""A weight or target that makes the loss overflow is refused before the optimiser
runs, naming the goal: ``funicular optimize`` exits 2 with one line and writes nothing
(it used to print a report with ``loss inf`` and then fail writing the result)."""

import json

import pytest

from funicular.cli import main
from funicular.design import ForceDensity, TargetForce, TargetHeight, optimize
from funicular.errors import ModelError
from funicular.examples import build


def goals_document(goal):
    return {"format": "funicular-goals", "version": 1,
            "parameters": [{"kind": "force_density", "springs": "all", "min": 0.1}],
            "goals": [{"kind": "load_path", "weight": 1e-3}, goal]}  # fmt: skip


HUGE_WEIGHT = {"kind": "force", "springs": {"group": "boundary"}, "target": 20.0,
               "weight": 1e308}  # fmt: skip


def test_the_command_exits_2_naming_the_goal_and_writes_nothing(tmp_path, capsys):
    goals = tmp_path / "goals.json"
    goals.write_text(json.dumps(goals_document(HUGE_WEIGHT)))
    out, figure = tmp_path / "result.json", tmp_path / "figure.png"
    code = main(["optimize", "cable-net", "--goals", str(goals), "-o", str(out),
                 "--figure", str(figure)])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 2
    assert captured.err.strip() == (
        "funicular: error: goal 2 (force): its loss term overflows at the start "
        "(weight 1e+308); give it a smaller weight or a nearer target"
    )
    assert "loss inf" not in captured.out and "wrote" not in captured.out
    assert not out.exists() and not figure.exists()
    assert list(tmp_path.iterdir()) == [goals]


def test_a_far_target_overflows_too():
    model = build("cable-net", n=5)
    with pytest.raises(ModelError) as caught:
        optimize(model, [TargetHeight(particles=[12], target=-1e200)],
                 parameters=[ForceDensity(min=0.1)])  # fmt: skip
    assert str(caught.value) == (
        "goal 1 (position): its loss term overflows at the start (weight 1); give it a "
        "smaller weight or a nearer target"
    )


def test_a_large_weight_that_does_not_overflow_still_runs():
    model = build("cable-net", n=5)
    result = optimize(model, [TargetForce(group="boundary", target=20.0, weight=1e300)],
                      parameters=[ForceDensity(min=0.1)], max_iterations=3)  # fmt: skip
    assert result.loss < result.loss_initial < float("inf")
