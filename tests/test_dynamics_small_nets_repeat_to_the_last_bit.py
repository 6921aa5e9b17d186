"""A small net's motion is the same to the last bit from run to run with the default threads.

PARDISO's parallel factorisation sums in an order that changes from run to run, so two
runs of ``funicular simulate grid-25`` used to differ around the twelfth digit. Below
``PARALLEL_FROM`` free unknowns the step's factorisation now runs on one thread by
default; from there on every core, unless the caller asks for a count.
"""

import os

import numpy as np
import pytest

from funicular.examples import build, grid
from funicular.linalg import available_backends
from funicular.solvers.dynamics import ImplicitEulerIntegrator, StopRules, simulate
from funicular.solvers.dynamics.step_system import PARALLEL_FROM, StepSolver


@pytest.mark.parametrize("backend", available_backends())
def test_grid25_falls_the_same_way_every_time(backend):
    model = build("grid-25")
    runs = [
        simulate(model, drag=1.0, backend=backend, stop=StopRules(max_steps=120)).state
        for _ in range(3)
    ]
    for other in runs[1:]:
        assert np.array_equal(other.positions, runs[0].positions)
        assert np.array_equal(other.velocities, runs[0].velocities)


def test_one_thread_below_the_threshold_every_core_from_it():
    small = ImplicitEulerIntegrator(grid(20, inset=1))
    large = ImplicitEulerIntegrator(grid(40, inset=1))
    assert small.structure.n_free < PARALLEL_FROM <= large.structure.n_free
    assert small.solver.default_threads() == 1
    assert large.solver.default_threads() == (os.cpu_count() or 1)
    asked = ImplicitEulerIntegrator(grid(20, inset=1), factor_threads=2)
    assert isinstance(asked.solver, StepSolver) and asked.solver.factor_threads == 2
