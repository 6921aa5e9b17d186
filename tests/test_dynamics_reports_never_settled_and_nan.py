"""A model with no equilibrium ends on its limit and says so; a NaN never reaches the state."""

import numpy as np
import pytest

from funicular import Model, ModelBuilder
from funicular.examples import chain
from funicular.solvers.dynamics import INTEGRATORS, StopRules, simulate


def loose_particle_model() -> Model:
    return chain(4).with_particle([2.0, 1.0, 0.0], mass=1.0)  # held by nothing


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_unsupported_model_ends_on_its_limit_saying_never_settled(integrator):
    run = simulate(
        loose_particle_model(),
        integrator=integrator,
        stop=StopRules(max_speed=1e-3, max_time=1.0),
    )
    assert not run.settled
    assert run.stopped_by == "max_time"
    assert run.time == pytest.approx(1.0)
    assert "never settled" in run.reason
    assert run.free_falling == (5,)
    assert "free-falling (no support holds them): particles 5" in run.reason


def test_free_fall_is_exact_with_rk4():
    model = Model(positions=[[0.0, 0.0, 0.0]])
    run = simulate(model, integrator="rk4", dt=0.1, stop=StopRules(max_steps=10))
    assert run.state.positions[0, 2] == pytest.approx(-0.5 * 9.81 * 1.0**2, rel=1e-12)
    assert run.stopped_by == "max_steps"
    assert run.reason == "step limit of 10 steps reached at t = 1 s"


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_an_overflow_is_caught_at_the_step_it_appears(integrator):
    builder = ModelBuilder()  # a speck of dust under a huge load: its acceleration overflows
    builder.add_particle([0.0, 0.0, 0.0], mass=1e-200, load=[0.0, 0.0, -1e150])
    model = builder.build()
    seen = []
    run = simulate(
        model,
        integrator=integrator,
        stop=StopRules(max_steps=50),
        progress=lambda state, info: seen.append(np.isfinite(state.positions).all()),
    )
    assert run.stopped_by == "non_finite"
    assert not run.settled
    assert run.steps < 50 and len(seen) == run.steps and all(seen)
    assert run.reason.startswith(
        f"non-finite values (NaN or infinity) appeared at step {run.steps + 1} "
    )
    assert "on particle 0;" in run.reason
    assert np.isfinite(run.state.positions).all() and np.isfinite(run.state.velocities).all()
    assert run.steps == 0  # the first step overflows
    assert np.array_equal(run.state.positions, model.positions)
