"""Session.undo_step: edits submitted in one block are one undo step, whatever they change."""

import numpy as np

from funicular.examples import grid
from funicular.io.model_file import model_document
from funicular.session import Session


def _model(session):
    session.flush()
    return session.model


def test_a_block_of_topology_edits_is_undone_at_once_and_redone_at_once():
    session = Session(grid(4, inset=1, stiffness=500.0), dt=0.02, drag=1.0)
    session.step(5)  # moving: undo must keep the motion of the particles that stay
    before = model_document(_model(session))
    steps = session.undo_steps
    with session.undo_step():
        i = session.add_particle([1.5, 1.5, 0.5])
        session.add_spring(i, 0, stiffness=200.0)
        session.remove_particle(3)  # indices shift: the step's mappings compose
        session.subdivide_spring(0, 0.5, n=3)
    after = model_document(_model(session))
    assert session.undo_steps == steps + 1
    session.step(2)
    moved = np.array(session.state.positions)
    session.undo()
    assert model_document(_model(session)) == before
    kept = [p for p in range(16) if p != 3]
    # the particles that stayed keep where they had moved to (supports sit on the model)
    free = ~_model(session).fixed.any(axis=1)
    np.testing.assert_array_equal(
        session.state.positions[[p for p in kept if free[p]]],
        moved[[kept.index(p) for p in kept if free[p]]],
    )
    session.redo()
    assert model_document(_model(session)) == after


def test_edits_outside_the_block_stay_steps_of_their_own_and_blocks_nest():
    session = Session(grid(4, inset=1, stiffness=500.0))
    steps = session.undo_steps
    with session.undo_step():
        session.add_particle([0.0, 0.0, 1.0])
        with session.undo_step():  # an inner block belongs to the outer one
            session.add_particle([1.0, 0.0, 1.0])
    session.add_particle([2.0, 0.0, 1.0])
    _model(session)
    assert session.undo_steps == steps + 2
    session.undo()
    assert _model(session).n_particles == 18
    session.undo()
    assert _model(session).n_particles == 16
