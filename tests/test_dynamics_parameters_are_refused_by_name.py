"""Every parameter of a run or an integrator is checked at once, and the message names it."""

import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import ModelError, SolverError, State
from funicular.examples import chain
from funicular.solvers.dynamics import (
    Integrator,
    MotionSystem,
    StopRules,
    make_integrator,
    simulate,
)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"dt": 0}, "dt must be a finite number > 0, got 0"),
        ({"dt": -0.1}, "dt must be a finite number > 0, got -0.1"),
        ({"dt": float("nan")}, "dt must be a finite number, got nan"),
        ({"dt": "1/30"}, "dt must be a number, got '1/30'"),
        ({"drag": -1.0}, "drag must be a finite number >= 0, got -1.0"),
        ({"drag": float("inf")}, "drag must be a finite number, got inf"),
        (
            {"integrator": "euler"},
            "unknown integrator 'euler'; use 'implicit', 'rk4', 'semi-implicit'",
        ),
        ({"max_substeps": 0}, "max_substeps must be an integer >= 1, got 0"),
        ({"max_substeps": 2.5}, "max_substeps must be an integer >= 1, got 2.5"),
        ({"record_every": 0}, "record_every must be an integer >= 1, got 0"),
        ({"record_every": True}, "record_every must be an integer >= 1, got True"),
        ({"record_times": [0.1, -1.0]}, "record_times must be finite times >= 0, got -1.0"),
        ({"record_times": ["x"]}, "record_times must be finite times >= 0, got 'x'"),
        ({"record_times": False}, "record_times must be a sequence of times, got False"),
        ({"record_times": "0.5"}, "record_times must be a sequence of times, got '0.5'"),
        ({"kinetic_damping": "yes"}, "kinetic_damping must be true or false, got 'yes'"),
        ({"progress": 3}, "progress must be callable, got int"),
        ({"stop": {"max_time": 1}}, "stop must be a StopRules, got dict"),
        (
            {"warm_start": (np.zeros((7, 3)),) * 2},
            "warm_start must be a State or a Simulation, got tuple",
        ),
        ({"dt": 1e300}, "dt must be at most 1e+30 (its square enters the step), got 1e+300"),
        ({"blas_threads": 0}, "blas_threads must be an integer >= 1 or None, got 0"),
        ({"factor_threads": 1.5}, "factor_threads must be an integer >= 1 or None, got 1.5"),
    ],
)
def test_simulate_refuses_a_bad_parameter_by_name(options, message):
    with pytest.raises(ModelError, match=f"^{re.escape(message)}$"):
        simulate(chain(6), **options)


def test_an_unknown_back_end_is_refused_for_every_scheme():
    for name in ("implicit", "rk4"):
        with pytest.raises(SolverError, match="^unknown linear solver back end 'mumps'; use one"):
            make_integrator(chain(4), name, backend="mumps")


@pytest.mark.parametrize(
    ("rules", "message"),
    [
        ({"max_time": 0}, "stop rule max_time must be a finite number > 0, got 0"),
        ({"max_speed": "fast"}, "stop rule max_speed must be a number, got 'fast'"),
        (
            {"equilibrium_residual": -1},
            "stop rule equilibrium_residual must be a finite number > 0",
        ),
        ({"max_steps": 0}, "stop rule max_steps must be an integer >= 1, got 0"),
    ],
)
def test_stop_rules_refuse_a_bad_limit_by_name(rules, message):
    with pytest.raises(ModelError, match=f"^{re.escape(message)}"):
        StopRules(**rules)


def test_a_step_refuses_a_bad_dt_and_leaves_nothing_changed():
    integrator = Integrator(chain(4), "rk4")
    state = State.of(integrator.model.positions)
    for dt in (0.0, -1.0, float("inf")):
        with pytest.raises(ModelError, match="^dt must be a finite number"):
            integrator.step(state, dt)
    assert integrator.step(state, 0.01)[0].time == pytest.approx(0.01)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"gravity": 1e308}, "the total applied load overflows to infinity"),
        ({"mass": 1e308}, "particle 1: its load (mass × gravity plus point load) overflows"),
    ],
)
def test_loads_that_overflow_are_refused_before_any_step(changes, message):
    # a model changed after it was checked (arrays assigned directly): the motion
    # system refuses it, and simulate, which validates the model first, too
    model = chain(6)
    if "gravity" in changes:
        model = model.replace(validate=False, gravity=np.array([0.0, 0.0, -changes["gravity"]]))
    else:
        masses = np.where(np.arange(model.n_particles) == 1, changes["mass"], model.masses)
        model = model.replace(validate=False, masses=masses)
    with pytest.raises(ModelError, match=f"^{re.escape(message)}"):
        MotionSystem(model)
    with pytest.raises(ModelError, match="overflows"):
        simulate(model)
    with pytest.raises(ModelError, match="overflows|is too large"):
        chain(6, **changes)  # the model's own validation, when it is built


ANYTHING = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-3, 3),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=3),
    st.lists(st.floats(-1, 1), max_size=2),
)


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from(
        ["dt", "drag", "max_substeps", "record_every", "record_times", "kinetic_damping"]
        + ["blas_threads", "factor_threads", "integrator", "backend"]
    ),
    ANYTHING,
)
def test_any_value_of_any_parameter_runs_or_is_refused_by_name(name, value):
    try:
        run = simulate(chain(3), stop=StopRules(max_steps=3), **{name: value})
    except (ModelError, SolverError) as exc:
        assert name.split("_")[0] in str(exc) or "back end" in str(exc), str(exc)
    else:
        assert run.steps >= 1 and np.isfinite(run.state.positions).all()
