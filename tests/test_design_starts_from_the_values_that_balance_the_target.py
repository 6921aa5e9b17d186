"""Shape goals start from the values that hold the target form in equilibrium.

When the position goals name every free coordinate, the equilibrium equations at
the target form are linear in the spring values and loads: their least-squares
solution is the optimiser's start when it does better than the model's values.
And the least-squares (Gauss–Newton) method takes only what it can: bounds and
sums of squares.
"""

import json

import numpy as np
import pytest

from design_nets import random_net
from funicular import solve
from funicular.cli import main
from funicular.design import optimize
from funicular.design.problem import DesignProblem, compile_design
from funicular.design.target_start import target_start
from funicular.errors import ModelError
from funicular.examples import chain, grid


def shape_goals(model, positions, parameters, axes="xyz"):
    free = np.flatnonzero(~model.fixed.all(axis=1))
    target = positions[free][:, ["xyz".index(a) for a in axes]]
    return {
        "format": "funicular-goals",
        "version": 1,
        "parameters": parameters,
        "goals": [
            {
                "kind": "position",
                "particles": free.tolist(),
                "axes": axes,
                "target": target.tolist(),
            }
        ],  # fmt: skip
    }


def hung(model, rng):
    target = model.replace(springs_rest_lengths=rng.uniform(0.85, 1.15, model.n_springs))
    return solve(target, tolerance=1e-14)  # a target as exact as the solver makes it


REST = [{"kind": "rest_length", "springs": "all", "min": 0.3, "max": 3.0}]


def test_a_reachable_target_is_balanced_exactly_before_any_iteration():
    rng = np.random.default_rng(3)
    model = grid(9, inset=0, stiffness=60.0)
    target = hung(model, rng)
    problem = DesignProblem(
        model, compile_design(model, shape_goals(model, target.positions, REST))
    )
    proposal = target_start(problem, problem.initial())
    assert proposal is not None and proposal.imbalance < 1e-10
    span = float(np.ptp(target.positions, axis=0).max())
    # the proposed values hold the target form: their equilibrium, found from the flat
    # drawing, is the target to the target's own solver tolerance, and from the target
    # it does not move
    assert problem.loss(proposal.parameters) < 1e-14 * span**2
    from_target = DesignProblem(model, problem.design)
    from_target.forward.last = proposal.positions
    assert from_target.loss(proposal.parameters) < 1e-22 * span**2
    result = optimize(model, shape_goals(model, target.positions, REST))
    assert result.report.start == "target form" and result.converged, result.reason
    assert result.history[1] < 1e-16 * result.history[0]


def test_the_start_holds_loads_and_stiffnesses_too():
    rng = np.random.default_rng(8)
    model = chain(10, rest_length=1.0, stiffness=150.0, planar=True)
    target_model = model.replace(springs_stiffness=rng.uniform(100.0, 300.0, model.n_springs))
    free = np.flatnonzero(~model.fixed.all(axis=1))
    loads = target_model.loads.copy()
    loads[free, 2] = rng.uniform(-2.0, 0.0, len(free))
    target_model = target_model.replace(loads=loads)
    target = solve(target_model)
    parameters = [{"kind": "stiffness", "springs": "all", "min": 10.0, "max": 1e3},
                  {"kind": "load", "particles": free.tolist(), "axes": "z", "min": -5.0,
                   "max": 0.0}]  # fmt: skip
    result = optimize(model, shape_goals(model, target.positions, parameters))
    assert result.report.start == "target form" and result.converged, result.reason
    span = float(np.ptp(target.positions, axis=0).max())
    assert np.abs(result.equilibrium.positions - target.positions).max() < 1e-8 * span


def test_goals_on_some_coordinates_only_start_from_the_model():
    rng = np.random.default_rng(4)
    model = grid(6, inset=0, stiffness=60.0)
    target = hung(model, rng)
    goals = shape_goals(model, target.positions, REST, axes="z")
    problem = DesignProblem(model, compile_design(model, goals))
    assert target_start(problem, problem.initial()) is None
    result = optimize(model, goals, max_iterations=3)
    assert result.report.start == "model" and result.start_imbalance is None


def test_an_unreachable_target_is_balanced_as_well_as_it_can_be_and_reported():
    rng = np.random.default_rng(5)
    model = grid(6, inset=0, stiffness=60.0)
    target = hung(model, rng).positions.copy()
    free = ~model.fixed.all(axis=1)
    target[free, :2] += rng.normal(scale=0.05, size=(int(free.sum()), 2))  # no values hold it
    result = optimize(model, shape_goals(model, target, REST), max_iterations=50)
    if result.report.start == "target form":
        assert result.start_imbalance > 1e-6
        assert result.history[1] < result.history[0]
    assert result.loss <= result.history[0]
    off = optimize(model, shape_goals(model, target, REST), max_iterations=50, target_start=False)
    assert off.report.start == "model"


def test_least_squares_refuses_what_it_cannot_take():
    model = grid(5, inset=0, stiffness=60.0)
    goals = shape_goals(model, model.positions, REST)
    goals["goals"].append({"kind": "load_path", "weight": 1e-3})
    with pytest.raises(ModelError, match=(
        r"^goal 2 \(load_path\): the least-squares method needs every goal to be a sum of "
        r"squares, and a load path is not \(use L-BFGS-B\)$"
    )):  # fmt: skip
        optimize(model, goals, method="least-squares")
    goals["goals"].pop()
    goals["constraints"] = [{"kind": "force", "springs": "all", "min": 0.0}]
    with pytest.raises(ModelError, match=(
        r"^constraints need a constrained optimiser \(SLSQP or trust-constr\); "
        r"least-squares takes bounds only$"
    )):  # fmt: skip
        optimize(model, goals, method="least-squares")


def test_the_command_reports_the_start_and_takes_the_method(tmp_path, capsys):
    rng = np.random.default_rng(6)
    model = grid(6, inset=0, stiffness=60.0)
    target = hung(model, rng)
    model_path = tmp_path / "net.json"
    from funicular.io.model_file import write_model

    write_model(model_path, model)
    goals = tmp_path / "goals.json"
    goals.write_text(json.dumps(shape_goals(model, target.positions, REST)))
    code = main(["optimize", str(model_path), "--goals", str(goals), "-o",
                 str(tmp_path / "r.json")])  # fmt: skip
    text = capsys.readouterr().out
    assert code == 0, text
    assert "start: the values that balance the target form (out of balance by" in text
    code = main(["optimize", str(model_path), "--goals", str(goals), "--method",
                 "least-squares", "--no-target-start", "--json"])  # fmt: skip
    report = json.loads(capsys.readouterr().out)
    assert code == 0 and report["method"] == "least-squares" and report["start"] == "model"
    assert report["loss"] < 1e-12 * report["loss_initial"]


def test_bounds_that_bind_or_meet_are_kept_by_the_start():
    rng = np.random.default_rng(9)
    model = grid(6, inset=0, stiffness=60.0)
    target = hung(model, rng)
    m = model.n_springs
    parameters = [
        {"kind": "rest_length", "springs": list(range(1, m)), "min": 0.95, "max": 1.05},
        {"kind": "rest_length", "springs": [0], "min": 1.0, "max": 1.0},  # pinned
    ]
    goals = shape_goals(model, target.positions, parameters)
    problem = DesignProblem(model, compile_design(model, goals))
    proposal = target_start(problem, problem.initial())
    assert proposal is not None
    p = proposal.parameters
    assert p[-1] == 1.0 and np.all((p[:-1] >= 0.95) & (p[:-1] <= 1.05))
    assert np.any(np.isclose(p[:-1], 0.95) | np.isclose(p[:-1], 1.05))  # some bound binds
    assert proposal.imbalance > 1e-6  # the target needs values outside the bounds
    result = optimize(model, goals, max_iterations=30)
    assert result.loss < result.loss_initial


@pytest.mark.parametrize("kind", ["rest_length", "stiffness"])
def test_cables_slack_in_the_target_stay_slack(kind):
    target_model = random_net("tension_only", 5, 5, 3)
    target = solve(target_model, tolerance=1e-14)
    assert (target.forces == 0).sum() >= 2  # some cables hang slack in the target
    rng = np.random.default_rng(1)
    model = target_model.copy()
    if kind == "rest_length":
        model = model.replace(
            springs_rest_lengths=target_model.springs_rest_lengths
            * rng.uniform(0.9, 1.1, model.n_springs)
        )
        parameters = [{"kind": kind, "springs": "all", "min": 0.2, "max": 3.0}]
    else:
        model = model.replace(
            springs_stiffness=target_model.springs_stiffness
            * rng.uniform(0.8, 1.2, model.n_springs)
        )
        parameters = [{"kind": kind, "springs": "all", "min": 1.0, "max": 500.0}]
    result = optimize(model, shape_goals(model, target.positions, parameters))
    assert result.report.start == "target form" and result.start_imbalance < 1e-9
    span = float(np.ptp(target.positions, axis=0).max())
    assert np.abs(result.equilibrium.positions - target.positions).max() < 1e-8 * span
    assert result.converged, result.reason
