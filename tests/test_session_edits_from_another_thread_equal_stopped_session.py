"""Edits sent from another thread while the session runs apply between steps, in order, and
give exactly what the same edits give a stopped session at the same steps."""

import threading
import time

import numpy as np

from funicular.examples import grid
from funicular.io.model_file import model_document
from funicular.session import Session
from funicular.solvers.dynamics import StopRules

STEPS = 80
SUPPORT = 7  # node (1, 1) of the 6 × 6 grid


def edits():
    return [
        ("move_support", lambda s: s.move_support(SUPPORT, [1.0, 1.0, 0.5])),
        ("set rest length", lambda s: s.set_rest_lengths(scale=1.1)),
        ("add_spring", lambda s: s.add_spring(0, 7, stiffness=500.0)),
        ("remove_spring", lambda s: s.remove_spring(3)),
    ]


def test_edits_from_another_thread_equal_the_same_edits_on_a_stopped_session():
    model = grid(6, inset=1, stiffness=1e3)
    assert model.fixed[SUPPORT].all()
    running = Session(model, dt=0.01, drag=1.0)
    running.start(StopRules(max_steps=STEPS), realtime=True)

    def editor():
        for k, (_, edit) in enumerate(edits()):
            deadline = time.monotonic() + 10
            while running.steps < 12 * (k + 1) and time.monotonic() < deadline:
                time.sleep(0.001)
            edit(running)

    thread = threading.Thread(target=editor)
    thread.start()
    thread.join(20)
    assert running.wait(20)
    assert running.errors == []
    assert running.steps == STEPS
    applied = list(running.log)
    assert [name for _, _, name in applied] == [name for name, _ in edits()]
    steps = [step for step, _, _ in applied]
    assert steps == sorted(steps) and 0 < steps[0] and steps[-1] < STEPS

    stopped = Session(model, dt=0.01, drag=1.0)
    for step, (_, edit) in zip(steps, edits(), strict=True):
        stopped.step(step - stopped.steps)
        edit(stopped)
        stopped.flush()
    stopped.step(STEPS - stopped.steps)
    assert [(s, n) for s, _, n in stopped.log] == [(s, n) for s, _, n in applied]
    assert model_document(stopped.model) == model_document(running.model)
    np.testing.assert_allclose(stopped.state.positions, running.state.positions, rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        stopped.state.velocities, running.state.velocities, rtol=0, atol=1e-10
    )
    assert stopped.time == running.time
