"""A background run that meets a NaN or a step too large for rk4 stops and says why."""

import time

import numpy as np
import pytest

from funicular import ModelBuilder, SolverError
from funicular.examples import chain
from funicular.session import Session
from funicular.solvers.dynamics import StopRules


def test_a_nan_stops_the_background_run_and_is_reported():
    builder = ModelBuilder()
    builder.add_particle([0.0, 0.0, 0.0], mass=1e-200, load=[0.0, 0.0, -1e150])
    s = Session(builder.build())
    s.start(StopRules(max_steps=10), realtime=False)
    assert s.wait(10)
    assert s.last_report.stopped_by == "non_finite"
    assert len(s.errors) == 1 and s.errors[0].startswith("non-finite values (NaN or infinity)")
    assert np.isfinite(s.state.positions).all()


def test_rk4_too_stiff_for_its_step_stops_with_the_reason():
    s = Session(chain(4, stiffness=1e12), integrator="rk4")
    with pytest.raises(SolverError, match="more than max_substeps = 1000"):
        s.step(1)
    s.start(realtime=False)
    assert s.wait(10)
    assert len(s.errors) == 1
    assert s.errors[0].startswith("the background run stopped: SolverError: rk4: the step dt")
    s.set_integrator("implicit")
    s.step(3)  # the session goes on with a stable integrator
    assert s.steps == 3 and s.integrator == "implicit"


def test_a_static_solve_the_solver_refuses_is_reported_and_the_run_goes_on():
    s = Session(chain(4), dt=0.01)
    s.start(realtime=False)
    try:
        s.solve_static(tolerance=float("nan"))
        s.flush()
        steps = s.steps
        # bounded by the clock, not by a count of checks: a check returns at once when
        # nothing is queued, and on a busy machine ten thousand of them can pass before
        # the background thread gets a core for its next step
        deadline = time.monotonic() + 10.0
        while s.steps == steps and time.monotonic() < deadline:
            s.flush(timeout=0.01)
            time.sleep(0.001)
        assert s.running and s.steps > steps
    finally:
        s.stop()
    assert s.errors == ["solve_static: tolerance must be a positive number, got nan"]
