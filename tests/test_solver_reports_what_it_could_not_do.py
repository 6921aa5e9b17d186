"""No equilibrium, round-off, iteration bounds: the solver stops and says why; it never hangs."""

import numpy as np
import pytest

from funicular import Model, solve
from funicular.examples import chain, grid


def test_an_unsupported_part_is_named_and_nothing_is_iterated():
    m = chain(4, rest_length=1.0, span=4.0, stiffness=1e3)
    # a second chain hanging from nothing
    a = m.add_particle([0, 5, 0])
    b = m.add_particle([1, 5, 0])
    m.add_spring(a, b, stiffness=1e3)
    result = solve(m)
    assert not result.converged
    assert result.iterations == 0
    assert result.unsupported == (a, b)
    assert result.reason == (
        "no equilibrium: 2 particles (5, 6) restrained in no z direction under a net load "
        "[0.0, 0.0, -19.62] — they fall forever"
    )


def test_a_part_held_sideways_only_still_falls():
    m = Model()
    a = m.add_particle([0, 0, 0], fixed="xy")
    b = m.add_particle([1, 0, 0])
    m.add_spring(a, b, stiffness=10.0)
    result = solve(m)
    assert not result.converged and result.unsupported == (0, 1)
    assert "restrained in no z direction" in result.reason


def test_the_iteration_bound_is_respected_and_reported():
    result = solve(grid(10, inset=2, stiffness=1e4), max_iterations=3)
    assert not result.converged
    assert result.iterations <= 3
    assert result.reason == "not converged within 3 iterations"
    # one entry per iteration, plus one at the end of each stiffness-continuation stage
    assert len(result.history) <= 3 + 12


@pytest.mark.parametrize("ratio", [1e-2, 1e0, 1e2, 1e4, 1e6, 1e8])
def test_chains_converge_for_stiffness_over_weight_from_1e_minus_2_to_1e8(ratio):
    n, span = 20, 10.0
    weight = 9.81 * (n - 1)
    a = 1.2 * span / n
    model = chain(n, rest_length=a, span=span, stiffness=ratio * weight / a)
    result = solve(model)
    # forces k (l - L) carry a round-off of k·eps·span: beyond k·L/W ~ 1e5 that floor
    # exceeds 1e-9 of the weight, and the solver must say so rather than claim convergence
    floor = np.finfo(float).eps * ratio * weight / a * span / weight
    if floor < 1e-10:
        assert result.converged, result.reason
        assert result.relative_residual <= 1e-9
    else:
        assert result.converged or result.roundoff_limited, result.reason
        assert result.relative_residual <= max(1e-9, 10 * floor)
    assert result.stable


@pytest.mark.parametrize("ratio", [1e0, 1e4, 1e6])
def test_grids_converge_for_stiffness_over_weight_up_to_1e6(ratio):
    n = 8
    model = grid(n, inset=1)
    weight = 9.81 * n * n
    model.springs_stiffness[:] = ratio * weight
    result = solve(model)
    assert result.converged or result.roundoff_limited, result.reason
    assert result.relative_residual < 1e-8


def test_extreme_stiffness_reports_round_off_instead_of_failing_silently():
    model = chain(30, rest_length=0.4, span=10.0, stiffness=1e15)
    result = solve(model, tolerance=1e-15)
    assert not result.converged
    assert result.roundoff_limited
    assert result.reason.startswith("round-off limits the residual")
    assert result.relative_residual < 0.1


def test_bad_solver_arguments_are_refused():
    with pytest.raises(ValueError, match="tolerance must be a positive number"):
        solve(chain(3), tolerance=0.0)
    with pytest.raises(ValueError, match="positions must have shape"):
        solve(chain(3), positions=np.zeros((2, 3)))
