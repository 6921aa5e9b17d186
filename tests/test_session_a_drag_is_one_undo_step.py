"""The moves of one support drag are a single undo step and keep a single snapshot."""

import numpy as np

from funicular.examples import grid
from funicular.session import Session


def test_consecutive_moves_of_one_support_undo_together():
    model = grid(6, inset=1)
    session = Session(model)
    support = int(np.flatnonzero(model.fixed.all(axis=1))[0])
    start = model.positions[support].copy()
    for step in range(1, 21):
        session.move_support(support, start + [0.0, 0.0, 0.05 * step])
    session.flush()
    assert session.undo_steps == 1
    np.testing.assert_allclose(session.model.positions[support], start + [0, 0, 1.0])
    session.undo()
    session.flush()
    np.testing.assert_allclose(session.model.positions[support], start)


def test_moves_of_two_supports_or_after_an_undo_stay_separate_steps():
    model = grid(6, inset=1)
    session = Session(model)
    a, b = (int(i) for i in np.flatnonzero(model.fixed.all(axis=1))[:2])
    pa, pb = model.positions[a].copy(), model.positions[b].copy()
    session.move_support(a, pa + [0, 0, 1.0])
    session.move_support(b, pb + [0, 0, 1.0])
    session.move_support(a, pa + [0, 0, 2.0])
    session.flush()
    assert session.undo_steps == 3
    session.undo()
    session.flush()
    np.testing.assert_allclose(session.model.positions[a], pa + [0, 0, 1.0])
    session.move_support(a, pa + [0, 0, 3.0])  # a new drag after the undo: its own step
    session.flush()
    session.undo()
    session.flush()
    np.testing.assert_allclose(session.model.positions[a], pa + [0, 0, 1.0])
    np.testing.assert_allclose(session.model.positions[b], pb + [0, 0, 1.0])
