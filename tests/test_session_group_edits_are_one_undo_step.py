"""Edits of several particles or springs at once apply to all of them and undo as one step."""

import numpy as np

from funicular.examples import grid
from funicular.io.model_file import model_document
from funicular.session import Session


def test_fix_load_mass_and_group_of_a_selection():
    model = grid(5, inset=1)
    s = Session(model)
    picked = [11, 12, 13]
    s.fix(picked, "z")
    s.set_load(picked, [0.0, 0.0, -2.0])
    s.set_mass(picked, 0.5)
    s.set_group([0, 1, 2], "edge")
    s.flush()
    m = s.model
    assert m.fixed[picked, 2].all() and not m.fixed[picked, :2].any()
    np.testing.assert_array_equal(m.loads[picked], [[0.0, 0.0, -2.0]] * 3)
    np.testing.assert_array_equal(m.masses[picked], 0.5)
    assert list(m.springs_groups[:3]) == ["edge"] * 3
    s.set_rest_lengths(scale=2.0, group="edge")
    s.flush()
    np.testing.assert_allclose(s.model.springs_rest_lengths[:3], 2 * model.springs_rest_lengths[:3])
    assert s.undo_steps == 5
    for _ in range(5):
        s.undo()
    s.flush()
    assert model_document(s.model) == model_document(model)


def test_a_slider_on_one_value_is_one_undo_step():
    model = grid(4, inset=1)
    s = Session(model)
    for k in range(1, 11):
        s.set_load(5, [0.0, 0.0, -0.1 * k])
        s.step(1)  # applied one by one, as a slider's moves arrive
    assert s.undo_steps == 1
    s.undo()
    s.flush()
    np.testing.assert_array_equal(s.model.loads, model.loads)
