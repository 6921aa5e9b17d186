"""solve, simulate and optimize return one family of results and take one options class each.

Every result is a state (positions, velocities where there are any, forces, reactions)
and a report (converged, reason in words, stopped_by, iterations, residual, seconds,
back end) with the same ``to_dict`` keys; every options class refuses a bad value by
naming the field; a force-density model refuses, by name, what it would ignore.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import (
    DynamicsOptions,
    ModelBuilder,
    NewtonOptions,
    OptimizerOptions,
    RestLength,
    StopRules,
    TargetHeight,
    optimize,
    simulate,
    solve,
)
from funicular.analysis import particles_reactions, particles_residuals, springs_forces
from funicular.errors import ModelError
from funicular.examples import build, chain
from funicular.results import FormState, Report, Result

REPORT_KEYS = [f.name for f in dataclasses.fields(Report)]


@pytest.fixture(scope="module")
def three():
    model = chain(6)
    hung = solve(model)
    shaped = optimize(
        model,
        [TargetHeight(particles=[3], target=[float(hung.positions[3, 2]) - 0.2])],
        parameters=[RestLength(shared=True, min=0.5, max=2.0)],
    )
    moved = simulate(model, drag=2.0, stop=StopRules(max_steps=20))
    return model, hung, shaped, moved


def test_the_three_results_share_the_base_and_the_dict_keys(three):
    model, *results = three
    n, m = model.n_particles, model.n_springs
    for r in results:
        assert isinstance(r, Result) and isinstance(r.report, Report)
        assert isinstance(r.state, FormState)
        assert r.state.positions.shape == r.state.reactions.shape == (n, 3)
        assert r.state.forces.shape == r.state.lengths.shape == (m,)
        doc = r.to_dict()
        assert list(doc)[: len(REPORT_KEYS)] == REPORT_KEYS and "state" in doc
        assert set(doc["state"]) >= {"positions", "velocities", "forces", "reactions"}
        # the attributes read off the result are the report's and the state's
        assert (r.converged, r.reason, r.iterations) == (
            r.report.converged,
            r.report.reason,
            r.report.iterations,
        )
        assert r.positions is r.state.positions
        with pytest.raises(dataclasses.FrozenInstanceError):
            r.report = r.report  # type: ignore[misc]


def test_velocities_are_there_only_where_there_is_motion(three):
    _, hung, shaped, moved = three
    assert hung.state.velocities is None and shaped.state.velocities is None
    assert moved.state.velocities.shape == moved.state.positions.shape
    assert moved.state.time == pytest.approx(20 / 30)


def test_each_report_says_what_stopped_it_in_words_and_as_a_rule(three):
    _, hung, shaped, moved = three
    assert (hung.report.stopped_by, hung.report.reason) == ("converged", "converged")
    assert moved.report.stopped_by == "max_steps"
    assert moved.report.reason == "step limit of 20 steps reached at t = 0.666667 s"
    assert shaped.report.stopped_by == "converged"
    assert shaped.report.reason.startswith("converged: ")
    # SciPy's own text is kept, but never as the reason
    assert shaped.report.optimizer_message.startswith("CONVERGENCE")
    assert shaped.report.optimizer_message not in shaped.report.reason


def test_the_forces_of_a_simulation_are_those_of_its_last_state(three):
    model, _, _, moved = three
    x = moved.state.positions
    assert np.array_equal(moved.state.forces, springs_forces(model, x))
    assert np.array_equal(moved.state.reactions, particles_reactions(model, x))
    assert moved.report.residual == np.abs(particles_residuals(model, x)).max()


def test_a_simulation_goes_on_from_an_earlier_one_as_a_warm_start():
    model = chain(6)
    stop = StopRules(max_steps=10)
    options = DynamicsOptions(integrator="rk4", drag=2.0)  # no memory between steps
    first = simulate(model, options=options, stop=stop)
    second = simulate(model, options=options, stop=stop, warm_start=first)
    whole = simulate(model, options=options, stop=StopRules(max_steps=20))
    assert second.state.time == pytest.approx(whole.state.time)
    np.testing.assert_array_equal(second.state.positions, whole.state.positions)


def test_the_keywords_and_the_options_give_the_same_answer():
    model = chain(8)
    by_keywords = solve(model, tolerance=1e-11, max_iterations=80)
    by_options = solve(model, options=NewtonOptions(tolerance=1e-11, max_iterations=80))
    np.testing.assert_array_equal(by_keywords.positions, by_options.positions)
    assert by_keywords.history == by_options.history
    a = simulate(model, dt=0.02, drag=1.0, stop=StopRules(max_steps=15))
    b = simulate(model, options=DynamicsOptions(dt=0.02, drag=1.0), stop=StopRules(max_steps=15))
    np.testing.assert_array_equal(a.state.positions, b.state.positions)


def test_a_setting_given_twice_is_refused_by_name():
    with pytest.raises(ModelError) as info:
        solve(chain(3), options=NewtonOptions(), tolerance=1e-6)
    assert str(info.value) == "tolerance is given twice: as a keyword and in options; give one"
    with pytest.raises(ModelError) as info:
        simulate(chain(3), options=DynamicsOptions(), dt=0.1)
    assert str(info.value) == "dt is given twice: as a keyword and in options; give one"
    with pytest.raises(ModelError) as info:
        solve(chain(3), options=DynamicsOptions())
    assert str(info.value) == "options must be a NewtonOptions, got DynamicsOptions"


# -- options refuse bad values by name ---------------------------------------------

NOT_A_NUMBER = st.one_of(st.text(max_size=5), st.booleans(), st.none(), st.lists(st.integers()))
NOT_POSITIVE = st.one_of(
    st.floats(max_value=0.0, allow_nan=False),
    st.just(math.nan),
    st.just(math.inf),
    NOT_A_NUMBER,
)
NOT_A_COUNT = st.one_of(
    st.integers(max_value=0), st.floats(allow_nan=True), st.booleans(), st.text(max_size=5)
)
NOT_A_THREAD_COUNT = st.one_of(st.integers(max_value=0), st.booleans(), st.text(max_size=3))
NOT_A_FLAG = st.one_of(st.integers(), st.text(max_size=3), st.none(), st.floats())

BAD = [
    (NewtonOptions, "tolerance", NOT_POSITIVE),
    (NewtonOptions, "max_iterations", NOT_A_COUNT | st.none()),
    (NewtonOptions, "check_stability", NOT_A_FLAG),
    (NewtonOptions, "continuation", NOT_A_FLAG),
    (NewtonOptions, "start", st.text(max_size=8).filter(lambda s: s not in ("drawn",))),
    (NewtonOptions, "backend", st.integers() | st.floats() | st.booleans()),
    (NewtonOptions, "blas_threads", NOT_A_THREAD_COUNT),
    (NewtonOptions, "factor_threads", NOT_A_THREAD_COUNT),
    (DynamicsOptions, "dt", NOT_POSITIVE),
    (DynamicsOptions, "drag", st.floats(max_value=-1e-300) | NOT_A_NUMBER),
    (DynamicsOptions, "kinetic_damping", NOT_A_FLAG),
    (DynamicsOptions, "max_substeps", NOT_A_COUNT),
    (DynamicsOptions, "blas_threads", NOT_A_THREAD_COUNT),
    (DynamicsOptions, "factor_threads", NOT_A_THREAD_COUNT),
    (OptimizerOptions, "max_iterations", NOT_A_COUNT),
    (OptimizerOptions, "tolerance", NOT_POSITIVE.filter(lambda v: v is not None)),
    (OptimizerOptions, "blas_threads", NOT_A_THREAD_COUNT),
    (OptimizerOptions, "target_start", NOT_A_FLAG),
    (OptimizerOptions, "method", st.text(max_size=8).filter(lambda s: s.lower() != "slsqp")),
]


@pytest.mark.parametrize(
    ("cls", "name", "values"), BAD, ids=[f"{c.__name__}.{n}" for c, n, _ in BAD]
)
@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_options_refuse_a_bad_value_by_naming_the_field(cls, name, values, data):
    value = data.draw(values)
    if cls is NewtonOptions and name == "start" and value == "force-density":
        return  # a good value
    if name == "method" and value.lower() in ("l-bfgs-b", "trust-constr", "least-squares"):
        return
    with pytest.raises(ModelError) as info:
        cls(**{name: value})
    message = str(info.value)
    assert message.startswith(name) or message.startswith("unknown integrator"), message
    assert name in message


@pytest.mark.parametrize("cls", [NewtonOptions, DynamicsOptions, OptimizerOptions])
def test_options_are_frozen_and_replace_checks_like_the_constructor(cls):
    options = cls()
    field = dataclasses.fields(cls)[0].name
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(options, field, None)
    with pytest.raises(ModelError) as info:
        options.replace(colour="red")
    assert str(info.value) == f"{cls.__name__} has no setting 'colour'"
    assert options.changed() == {}


def test_an_unknown_integrator_is_refused_in_its_own_words():
    with pytest.raises(ModelError) as info:
        DynamicsOptions(integrator="leapfrog")
    assert str(info.value) == (
        "unknown integrator 'leapfrog'; use 'implicit', 'rk4', 'semi-implicit'"
    )


# -- a force-density model refuses what it would ignore -----------------------------

REFUSED = {
    "tolerance": (
        1e-6,
        "tolerance does not apply to a force-density model: one factorisation solves it "
        "to round-off, with no iterations to stop",
    ),
    "max_iterations": (
        20,
        "max_iterations does not apply to a force-density model: one factorisation solves "
        "it, with no iterations to bound",
    ),
    "check_stability": (
        False,
        "check_stability does not apply to a force-density model: its stability is read "
        "off the one factorisation it takes",
    ),
    "continuation": (
        False,
        "continuation does not apply to a force-density model: it has no stiffness to "
        "soften: its springs are force densities",
    ),
    "start": (
        "force-density",
        "start does not apply to a force-density model: it is linear, and one "
        "factorisation finds its form from any start",
    ),
}


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_a_force_density_model_refuses_an_iteration_setting_by_name(name):
    value, message = REFUSED[name]
    model = build("cable-net")
    with pytest.raises(ModelError) as info:
        solve(model, **{name: value})
    assert str(info.value) == message
    with pytest.raises(ModelError) as info:
        solve(model, options=NewtonOptions(**{name: value}))
    assert str(info.value) == message


def test_a_force_density_model_refuses_a_start_form_and_reports_its_real_stability():
    model = build("cable-net")
    with pytest.raises(ModelError) as info:
        solve(model, warm_start=model.positions)
    assert str(info.value) == (
        "warm_start does not apply to a force-density model: it is linear, and one "
        "factorisation finds its form from any start"
    )
    result = solve(model)  # the defaults given are no settings
    assert result.converged and result.report.stopped_by == "converged"
    assert result.stability.startswith("verified: the q-weighted Laplacian is positive definite")


def force_density_and_elastic():
    b = ModelBuilder()
    p = [b.add_particle([x, 0, 0], fixed=x in (0, 3)) for x in range(4)]
    for i, j in zip(p, p[1:], strict=False):
        b.add_spring(i, j, force_density=2.0)
    return b.build(), chain(3)


@pytest.mark.parametrize("model", force_density_and_elastic(), ids=["force-density", "elastic"])
@pytest.mark.parametrize(
    ("positions", "message"),
    [
        (np.zeros((2, 3)), "warm_start must have shape (4, 3), got (2, 3)"),
        (np.full((4, 3), np.nan), "warm_start: particle 0 has a non-finite position"),
        ("here", "warm_start must be numbers, got str"),
    ],
)
def test_bad_positions_are_a_model_error_with_one_message_on_every_model_kind(
    model, positions, message
):
    with pytest.raises(ModelError) as info:
        solve(model, warm_start=positions)
    assert str(info.value) == message


def test_an_earlier_answer_is_a_warm_start_and_the_old_keyword_still_works():
    model = chain(6)
    first = solve(model)
    again = solve(model, warm_start=first)
    assert again.iterations == 0 and again.converged
    with pytest.warns(DeprecationWarning, match=r"solve\(warm_start=\.\.\.\)"):
        old = solve(model, positions=first.positions)
    np.testing.assert_array_equal(old.positions, again.positions)
    with pytest.raises(ModelError) as info:
        solve(model, warm_start=first, positions=first.positions)
    assert str(info.value) == "warm_start and positions are one setting: give warm_start only"
