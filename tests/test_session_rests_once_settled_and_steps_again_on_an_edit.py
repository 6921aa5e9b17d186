"""A session started with ``rest`` stops stepping once settled and steps again on an edit.

The oracle of "settled" is Newton's static equilibrium (``funicular.solve``): the
resting form is that equilibrium, before and after an edit moved it.
"""

import time

import numpy as np

from funicular import solve
from funicular.examples import chain
from funicular.session import Session
from funicular.session.settling import settling_drag


def _until(predicate, timeout=120.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return False


def _equilibrium(model):
    return np.asarray(solve(model).positions)


def test_it_rests_in_equilibrium_wakes_on_an_edit_and_rests_again():
    model = chain(8, stiffness=500.0)
    s = Session(model, drag=settling_drag(model))
    s.start(realtime=False, rest=True)
    try:
        assert _until(lambda: s.resting)
        assert s.running and not s.paused and s.last_frame.settled
        np.testing.assert_allclose(s.state.positions, _equilibrium(s.model), atol=1e-5)
        steps, t = s.steps, s.time

        s.pause()  # a pause while resting, then resume: nothing moved, so no step
        assert s.paused and not s.resting
        s.resume()
        assert _until(lambda: s.resting)
        assert (s.steps, s.time) == (steps, t)

        s.set_gravity((0.0, 0.0, -20.0))  # an edit: it steps until settled again
        assert _until(lambda: s.steps > steps)
        assert _until(lambda: s.resting)
        assert s.time > t and s.last_frame.settled
        np.testing.assert_allclose(s.state.positions, _equilibrium(s.model), atol=1e-5)
    finally:
        s.stop()


def test_without_rest_it_steps_on_when_settled():
    model = chain(8, stiffness=500.0)
    s = Session(model, drag=settling_drag(model))
    s.start(realtime=False)
    try:
        assert _until(lambda: s.last_frame.settled)
        steps = s.steps
        assert _until(lambda: s.steps > steps + 10)
        assert not s.resting
    finally:
        s.stop()
