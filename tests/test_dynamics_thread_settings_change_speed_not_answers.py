"""Thread settings of the implicit step change its speed, never its answer.

The same fall of a grid with the BLAS pools left alone, NumPy's held to one thread, and
the factorisation (with PARDISO, its solves too) on one thread or every core, with every
sparse back end; and bad thread counts are refused by name.
"""

import numpy as np
import pytest

from funicular import ModelError
from funicular.examples import grid
from funicular.linalg import available_backends
from funicular.session import Session
from funicular.solvers.dynamics import ImplicitEulerIntegrator, Integrator, StopRules, simulate

SETTINGS = [
    dict(blas_threads=None),
    dict(blas_threads=1),
    dict(blas_threads=1, factor_threads=1),
    dict(blas_threads=1, factor_threads=2),
]


@pytest.mark.parametrize("backend", available_backends())
def test_the_fall_is_the_same_with_every_thread_setting(backend):
    model = grid(30, inset=4, stiffness=1e4)
    runs = [
        simulate(model, dt=1 / 30, drag=1.0, stop=StopRules(max_steps=40), backend=backend, **s)
        for s in SETTINGS
    ]
    first = runs[0].state.positions
    span = float(np.ptp(model.positions[:, 0]))
    assert np.abs(first - model.positions).max() > 0.1 * span  # it really fell
    for run in runs[1:]:
        np.testing.assert_allclose(run.state.positions, first, rtol=0, atol=1e-9 * span)


def session_integrator(session):
    """The integrator a session's loop steps with (the session coordinates the loop)."""
    return session._loop.stepper


def test_a_session_passes_its_thread_settings_to_the_step():
    session = Session(grid(8, inset=1), blas_threads=1, factor_threads=1)
    integrator = session_integrator(session)
    assert (integrator.blas_threads, integrator.factor_threads) == (1, 1)
    session.step(3)
    assert session.time == pytest.approx(3 / 30)


@pytest.mark.parametrize("name", ["blas_threads", "factor_threads"])
@pytest.mark.parametrize("value", [0, -2, True])
def test_bad_thread_counts_are_refused_by_name(name, value):
    with pytest.raises(ModelError, match=f"^{name} must be an integer >= 1 or None, got {value}$"):
        Integrator(grid(4, inset=1), **{name: value})
    with pytest.raises(ModelError, match=f"^{name} must be an integer >= 1 or None, got {value}$"):
        ImplicitEulerIntegrator(grid(4, inset=1), **{name: value})
