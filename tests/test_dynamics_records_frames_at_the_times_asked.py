"""Recording: frames land exactly on the times asked (the paper's Fig. 2 snapshots), or every
k steps including the first and the last state."""

import numpy as np
import pytest

from funicular import ModelError
from funicular.examples import chain
from funicular.solvers.dynamics import StopRules, simulate


def test_frames_land_exactly_on_the_requested_times():
    times = [0.5, 2.0, 3.0, 0.05]  # 0.05 falls inside the second step of 1/30 s
    run = simulate(chain(6), record_times=times, stop=StopRules(max_time=3.0))
    assert run.frames.times.tolist() == sorted(times)
    assert run.frames.positions.shape == (4, 7, 3)
    assert np.array_equal(run.frames.positions[-1], run.state.positions)
    assert run.time == 3.0


def test_record_every_keeps_the_first_and_last_states():
    run = simulate(chain(6), record_every=4, stop=StopRules(max_steps=10))
    assert run.frames.times == pytest.approx([0, 4 / 30, 8 / 30, 10 / 30])
    assert np.array_equal(run.frames.positions[0], chain(6).positions)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"record_every": 0}, "record_every must be an integer >= 1, got 0"),
        ({"record_times": [1.0, -1.0]}, "record_times must be finite times >= 0, got -1.0"),
        ({"dt": 0.0}, "dt must be a finite number > 0, got 0.0"),
        (
            {"integrator": "verlet"},
            "unknown integrator 'verlet'; use 'implicit', 'rk4', 'semi-implicit'",
        ),
        ({"drag": -1.0}, "drag must be a finite number >= 0, got -1.0"),
        ({"stop": StopRules}, "stop must be a StopRules, got type"),
    ],
)
def test_bad_options_are_refused_before_any_step(options, message):
    with pytest.raises(ModelError) as caught:
        simulate(chain(4), **options)
    assert str(caught.value) == message


def test_stop_rules_refuse_nonsense():
    with pytest.raises(ModelError, match="stop rule max_speed must be a finite number > 0, got 0"):
        StopRules(max_speed=0)
    with pytest.raises(ModelError, match="stop rule max_steps must be an integer >= 1, got 2.5"):
        StopRules(max_steps=2.5)
