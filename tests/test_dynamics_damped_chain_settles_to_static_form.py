"""A damped chain, released from its drawn straight line, comes to rest in the static form."""

import numpy as np
import pytest

from funicular import solve
from funicular.examples import chain
from funicular.solvers.dynamics import INTEGRATORS, StopRules, simulate

SPAN = 10.0


@pytest.fixture(scope="module")
def static_form():
    model = chain(8, span=SPAN, rest_length=1.5)
    result = solve(model, tolerance=1e-12)
    assert result.converged
    return model, result.positions


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_damped_chain_settles_to_the_static_solvers_form(static_form, integrator):
    model, expected = static_form
    model = model.replace(springs_damping=5.0)  # along the springs, on relative velocity
    run = simulate(
        model,
        integrator=integrator,
        drag=3.0,
        stop=StopRules(relative_residual=1e-11, max_speed=1e-9, max_time=120.0),
    )
    assert run.settled, run.reason
    assert run.stopped_by == "max_speed+relative_residual"
    assert np.abs(run.state.positions - expected).max() <= 1e-6 * SPAN


def test_kinetic_damping_settles_sooner_than_free_motion(static_form):
    model, expected = static_form
    rules = StopRules(relative_residual=1e-10, max_time=300.0)
    free = simulate(model, stop=rules)
    kinetic = simulate(model, kinetic_damping=True, stop=rules)
    assert kinetic.settled, kinetic.reason
    assert np.abs(kinetic.state.positions - expected).max() <= 1e-6 * SPAN
    assert kinetic.steps < free.steps / 2


def test_settle_limits_must_all_hold():
    model = chain(6)
    run = simulate(model, drag=2.0, stop=StopRules(max_speed=1e3, relative_residual=1e-8))
    # the speed limit holds at once; the residual one does not: the run goes on until both do
    assert run.settled and run.relative_residual <= 1e-8 and run.steps > 1
