"""replace_model keeps the clock going, or with ``restart`` starts it again from 0."""

import pytest

from funicular.examples import chain
from funicular.examples.nets import grid_net
from funicular.session import Session


@pytest.mark.parametrize("restart", [False, True])
def test_the_clock_after_a_new_model(restart):
    s = Session(chain(4), drag=1.0)
    s.step(6)
    t = s.time
    assert t == pytest.approx(6 * s.dt)
    s.replace_model(grid_net(3, 3, supports="corners"), restart=restart)
    s.flush()
    assert s.model.n_particles == 9
    assert s.time == (0.0 if restart else t)
    s.step(2)
    assert s.time == pytest.approx((0.0 if restart else t) + 2 * s.dt)
    later = s.time
    s.undo()  # the model before comes back; undo never rewinds the clock
    s.flush()
    assert s.model.n_particles == chain(4).n_particles and s.time == later
