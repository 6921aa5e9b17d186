"""Rest lengths stay between a tenth and ten times their drawn values unless told otherwise."""

import numpy as np
import pytest

import funicular
from funicular.design import design_from_dict, optimize
from funicular.design.goals import TargetHeight
from funicular.design.parameters import RestLength
from funicular.errors import ModelError
from funicular.examples.nets import grid_net


def net():
    model = grid_net(5, 5, 1.0, supports="corners", mass=1.0, stiffness=200.0)
    rest = model.springs_rest_lengths * np.linspace(0.8, 1.2, model.n_springs)
    return model.replace(springs_rest_lengths=rest)


def test_bounds_default_to_a_tenth_and_ten_times_each_drawn_rest_length():
    model = net()
    p = RestLength(springs="all").bind(model)
    np.testing.assert_allclose(p.lower, 0.1 * model.springs_rest_lengths)
    np.testing.assert_allclose(p.upper, 10.0 * model.springs_rest_lengths)
    shared = RestLength(springs="all", shared=True).bind(model)
    mean = float(model.springs_rest_lengths.mean())
    assert (shared.lower, shared.upper) == pytest.approx((0.1 * mean, 10.0 * mean))
    given = RestLength(springs="all", min=0.5, max_ratio=3.0).bind(model)
    assert given.lower == 0.5
    np.testing.assert_allclose(given.upper, 3.0 * model.springs_rest_lengths)


def test_an_unreachable_goal_drives_rest_lengths_to_their_bound_not_to_zero():
    model = net()
    z = float(funicular.solve(model).positions[12, 2])
    goals = [TargetHeight(particles=[12], target=z + 50.0)]  # far above the supports
    result = optimize(model, goals, parameters=[RestLength(springs="all")], max_iterations=60)
    rest, drawn = result.model.springs_rest_lengths, model.springs_rest_lengths
    assert (rest >= 0.1 * drawn * (1 - 1e-12)).all() and (rest <= 10 * drawn).all()
    assert np.isclose(rest, 0.1 * drawn, rtol=1e-9).any()  # some sit at the bound
    table = result.parameter_table[0]
    np.testing.assert_allclose(table["min"], 0.1 * drawn)  # the bounds are shown as numbers
    np.testing.assert_allclose(table["max"], 10.0 * drawn)
    assert table["at_bounds"] >= 1


@pytest.mark.parametrize(
    "entry, message",
    [
        ({"min_ratio": 0.0}, "'min_ratio' must be a finite number > 0, got 0.0"),
        ({"max_ratio": "big"}, "'max_ratio' must be a finite number > 0, got 'big'"),
        ({"min_ratio": 2.0, "max_ratio": 1.5}, "min_ratio 2 > max_ratio 1.5"),
        ({"min": 9.0}, r"spring 0: min 9 > max 8 \(a default bound is a ratio of its drawn"),
    ],
)
def test_bad_ratios_are_refused_by_name(entry, message):
    model = net()
    doc = {
        "format": "funicular-goals",
        "version": 1,
        "parameters": [{"kind": "rest_length", "springs": "all", **entry}],
        "goals": [{"kind": "position", "particles": [12], "axes": "z", "target": -1.0}],
    }
    with pytest.raises(ModelError, match=r"^parameter 1 \(rest_length\): " + message):
        design_from_dict(doc, model)
