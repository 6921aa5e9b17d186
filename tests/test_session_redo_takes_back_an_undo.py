"""redo takes an undone edit again (topology included); a new edit forgets what was undone."""

import numpy as np
import pytest

from funicular import ModelError
from funicular.examples import chain
from funicular.io.model_file import model_document
from funicular.session import Session


def test_undo_then_redo_restores_the_model_after_each_kind_of_edit():
    model = chain(6)
    s = Session(model, drag=1.0)
    s.step(3)
    s.remove_particle(2)
    s.add_spring(0, 3, stiffness=50.0)
    s.subdivide_spring(0, n=3)
    s.set_rest_lengths(2.0, springs=1)
    s.flush()
    after = model_document(s.model)
    for _ in range(4):
        s.undo()
    s.flush()
    assert model_document(s.model) == model_document(model)
    s.step(2)
    for _ in range(4):
        s.redo()
    s.flush()
    assert model_document(s.model) == after
    # particles that stayed keep their motion; supports sit where the model says
    fixed = s.model.fixed
    np.testing.assert_array_equal(
        np.where(fixed, s.state.positions, 0), np.where(fixed, s.model.positions, 0)
    )
    with pytest.raises(ModelError, match="^nothing to redo$"):
        s.redo()


def test_a_new_edit_after_undo_forgets_the_redo():
    s = Session(chain(4))
    s.set_mass(1, 3.0)
    s.undo()
    s.set_mass(2, 5.0)
    with pytest.raises(ModelError, match="^nothing to redo$"):
        s.redo()
    s.flush()
    assert s.model.masses[1] == 1.0 and s.model.masses[2] == 5.0


def test_redo_while_queued_checks_against_the_queued_future():
    s = Session(chain(4))
    s.add_particle([9.0, 0.0, 0.0])
    s.undo()
    s.redo()
    assert s.pending == 3
    j = s.add_particle([9.0, 1.0, 0.0])
    assert j == 6  # the redone particle is 5
    s.flush()
    assert s.model.n_particles == 7


def test_redo_steps_count_what_redo_can_take_again_queued_edits_included():
    s = Session(chain(4))
    assert (s.undo_steps, s.redo_steps) == (0, 0)
    s.set_mass(1, 3.0)
    s.set_mass(2, 5.0)
    s.undo()
    s.undo()
    assert s.pending == 4 and (s.undo_steps, s.redo_steps) == (0, 2)
    s.redo()
    s.flush()
    assert (s.undo_steps, s.redo_steps) == (1, 1)
    s.set_gravity((0.0, 0.0, -1.0))  # a new edit forgets what was undone
    assert (s.undo_steps, s.redo_steps) == (2, 0)
