"""Length-true forms: every spring at its design length; the limit is the inextensible catenary."""

import numpy as np
import pytest
from scipy.optimize import brentq

from funicular import ModelError, solve
from funicular.examples import build, catenary
from funicular.statics.lengthtrue import design_lengths, length_true


def inextensible_sag(length, span):
    """Sag of the inextensible catenary (reference solutions, section 2)."""
    a = brentq(lambda a: 2 * a * np.sinh(span / (2 * a)) - length, 1e-3 * span, 1e3 * span)
    return a * (np.cosh(span / (2 * a)) - 1)


def test_catenary_7_is_length_true_to_1e_9():
    model = catenary(7)
    lt = length_true(model, lengths="rest")
    assert lt.converged and lt.length_error <= 1e-9
    lengths = lt.result.lengths
    np.testing.assert_allclose(lengths, model.springs_rest_lengths, rtol=1e-9)
    assert lt.history[0] > 1e-6  # the elastic form was longer than designed


def test_length_true_catenary_of_200_masses_has_the_inextensible_sag():
    model = catenary(200, length=12.0, span=10.0)
    lt = length_true(model, lengths="rest")
    assert lt.converged and lt.length_error <= 1e-9
    sag = -lt.result.positions[:, 2].min()
    exact = inextensible_sag(12.0, 10.0)
    assert abs(sag - exact) / exact <= 1e-4
    # the elastic form of the same rest lengths, stretched, sags measurably more
    elastic = -solve(model).positions[:, 2].min()
    assert (elastic - exact) / exact > 10 * abs(sag - exact) / exact


@pytest.mark.slow
def test_grid25_length_true_to_1e_9():
    model = build("grid-25")
    target = 1.05 * design_lengths(model, "drawn")
    lt = length_true(model, lengths=target, method="update")
    assert lt.converged and lt.length_error <= 1e-9
    np.testing.assert_allclose(lt.result.lengths, target, rtol=1e-9)
    assert lt.iterations <= 40


def test_newton_and_updates_find_the_same_form():
    model = build("chains")
    newton = length_true(model, lengths="rest", method="newton")
    update = length_true(model, lengths="rest", method="update")
    assert newton.converged and update.converged
    assert "Newton" in newton.reason and update.iterations > newton.iterations
    np.testing.assert_allclose(newton.result.positions, update.result.positions, atol=1e-7)


def test_bad_design_lengths_are_named():
    model = catenary(7)
    with pytest.raises(ModelError, match="spring 2 has design length"):
        bad = model.springs_rest_lengths.copy()
        bad[2] = -1.0
        length_true(model, lengths=bad)
    with pytest.raises(ModelError, match="must give 8 values"):
        length_true(model, lengths=[1.0, 2.0])
    with pytest.raises(ModelError, match="'drawn', 'rest'"):
        length_true(model, lengths="longest")
    with pytest.raises(ModelError, match="method must be"):
        length_true(model, method="fast")
