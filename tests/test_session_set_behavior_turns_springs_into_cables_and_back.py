"""set_behavior makes springs cables or struts through the session: an undoable value edit."""

import numpy as np
import pytest

from funicular import ModelError
from funicular.analysis import springs_forces
from funicular.examples import chain
from funicular.session import Session


def _forces(s):
    return springs_forces(s.model, s.state.positions)


def test_a_strut_in_tension_goes_slack_and_undo_brings_its_force_back():
    s = Session(chain(4))
    s.flush()
    tension = _forces(s)
    assert (tension > 0).all()  # every link of the straight chain pulls
    s.set_behavior("compression_only", springs=[1])
    s.flush()
    assert s.model.springs_behavior.tolist() == [0, 2, 0, 0]
    forces = _forces(s)
    assert forces[1] == 0.0
    np.testing.assert_array_equal(np.delete(forces, 1), np.delete(tension, 1))
    s.set_behavior("tension_only")  # every spring a cable: all pull again
    s.flush()
    assert s.model.springs_behavior.tolist() == [1, 1, 1, 1]
    np.testing.assert_array_equal(_forces(s), tension)
    s.undo()
    s.flush()
    assert s.model.springs_behavior.tolist() == [0, 2, 0, 0]
    s.set_behavior(["elastic", "tension_only"], springs=[1, 2])
    s.flush()
    assert s.model.springs_behavior.tolist() == [0, 0, 1, 0]


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda s: s.set_behavior("rope"),
            "spring 0: unknown behavior 'rope'; expected one of 'elastic', 'tension_only', "
            "'compression_only'",
        ),
        (lambda s: s.set_behavior(["elastic"], springs=[0, 1]), "behavior: 1 values for 2 springs"),
        (
            lambda s: s.set_behavior("elastic", springs=[0], group="a"),
            "behavior: give springs or group, not both",
        ),  # fmt: skip
        (
            lambda s: s.set_behavior("elastic", springs=[9]),
            "spring 9 does not exist (the model has 4 springs)",
        ),
    ],
)
def test_a_bad_behavior_edit_is_refused_at_once_and_changes_nothing(call, message):
    s = Session(chain(4))
    with pytest.raises(ModelError) as caught:
        call(s)
    assert str(caught.value) == message
    assert s.pending == 0
    s.flush()
    assert s.model.springs_behavior.tolist() == [0, 0, 0, 0]
