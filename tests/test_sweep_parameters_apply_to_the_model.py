"""Sweep parameters: parsed, checked against the model, and applied as the names say."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.builder import ModelBuilder
from funicular.errors import ModelError
from funicular.model import Model
from funicular.sweep import parse_vary, plan_sweep, variant_model


def tagged_chain() -> Model:
    """Two supports, three masses, springs in groups 'a' and 'b', a point load on particle 2."""
    m = ModelBuilder(name="tagged")
    ids = [m.add_particle([float(i), 0.0, 0.0], fixed=i in (0, 4)) for i in range(5)]
    for i in range(4):
        m.add_spring(ids[i], ids[i + 1], stiffness=1e3, rest_length=1.1, group="ab"[i % 2])
    m.add_load(2, [0.0, 0.0, -4.0])
    return m.build()


def test_range_gives_count_evenly_spaced_values_with_exact_ends():
    assert parse_vary("gravity=5:15:3") == ("gravity", (5.0, 10.0, 15.0), False)
    name, values, listed = parse_vary("rest_length_scale=0.9:1.1:5")
    assert values == (0.9, 0.95, 1.0, 1.05, 1.1) and not listed


@settings(max_examples=60, deadline=None)
@given(
    start=st.floats(-1e6, 1e6, allow_nan=False),
    stop=st.floats(-1e6, 1e6, allow_nan=False),
    count=st.integers(2, 50),
)
def test_range_values_are_even_steps_from_start_exactly_to_stop(start, stop, count):
    _, values, _ = parse_vary(f"p={start!r}:{stop!r}:{count}")
    assert len(values) == count and values[0] == start and values[-1] == stop
    expected = np.linspace(start, stop, count)
    np.testing.assert_allclose(values, expected, rtol=1e-12, atol=1e-12 * abs(stop - start))
    steps = np.diff(values)
    assert np.all(steps >= 0) or np.all(steps <= 0)


@pytest.mark.parametrize(
    "text, message",
    [
        ("gravity", "write NAME=START:STOP:COUNT"),
        ("gravity=1:2", "a range is START:STOP:COUNT (three parts)"),
        ("gravity=1:2:0", "COUNT must be >= 1, got 0"),
        ("gravity=1:2:x", "COUNT 'x' is not a whole number"),
        ("gravity=1:2:1", "COUNT 1 needs START == STOP"),
        ("gravity=a,2", "'a' is not a number"),
        ("gravity=1:inf:3", "'inf' is not a finite number"),
    ],
)
def test_malformed_vary_is_refused_with_the_reason(text, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_vary(text)


@pytest.mark.parametrize(
    "vary, message",
    [
        ("colour=1:2:3", "vary colour: unknown parameter 'colour'"),
        ("rest_length_scale:ribs=1:2:3", "the model has no spring group 'ribs' (groups: a, b)"),
        ("support.2.z=0:1:2", "particle 2 is not supported along z (supported along z: 0, 4)"),
        ("support.9.z=0:1:2", "particle 9 does not exist (the model has 5)"),
        ("support.0.w=0:1:2", "the axis must be x, y or z, got 'w'"),
        ("support.0=0:1:2", "write support.INDEX.x|y|z"),
        ("load.x=0:1:2", "particle index 'x' is not a whole number"),
    ],
)
def test_unknown_or_mismatched_parameter_names_the_problem(vary, message):
    with pytest.raises(ModelError, match=message.replace("(", r"\(").replace(")", r"\)")):
        plan_sweep(tagged_chain(), [vary])


def test_builder_parameters_come_from_the_signature_and_keep_their_type():
    plan = plan_sweep("grid-25", ["n=4,6"], fixed={"inset": 1})
    assert plan.variants == ((4,), (6,))
    assert all(isinstance(v[0], int) for v in plan.variants)
    assert variant_model(plan, 1).n_particles == 36
    with pytest.raises(ModelError, match="vary n: must be a whole number, got 4.5"):
        plan_sweep("grid-25", ["n=4.5,6"])
    with pytest.raises(ModelError, match="fixed colour: grid-25 has no numeric parameter 'colour'"):
        plan_sweep("grid-25", ["n=4,6"], fixed={"colour": 1.0})
    with pytest.raises(ModelError, match="vary n: the parameter is also given in fixed"):
        plan_sweep("grid-25", ["n=4,6"], fixed={"n": 5, "inset": 1})
    with pytest.raises(ModelError, match="vary gravity: the parameter is given twice"):
        plan_sweep("grid-25", ["gravity=1,2", "gravity=3,4"])


def test_model_level_parameters_edit_exactly_what_they_name():
    base = tagged_chain()
    plan = plan_sweep(
        base,
        ["rest_length_scale:a=2", "stiffness_scale=3", "gravity=5", "support.4.z=-1", "load.2=10"],
    )
    m = variant_model(plan, 0)
    groups = base.springs_groups
    np.testing.assert_array_equal(m.springs_rest_lengths, np.where(groups == "a", 2.2, 1.1))
    np.testing.assert_array_equal(m.springs_k, np.full(4, 3e3))
    np.testing.assert_array_equal(m.gravity, [0.0, 0.0, -5.0])
    assert m.positions[4, 2] == -1.0 and np.array_equal(m.positions[:4], base.positions[:4])
    np.testing.assert_array_equal(m.loads[2], [0.0, 0.0, -10.0])
    np.testing.assert_array_equal(base.positions[4], [4.0, 0.0, 0.0])  # the base is untouched


def test_a_load_where_none_was_acts_along_gravity():
    plan = plan_sweep(tagged_chain(), ["load.1=7"])
    np.testing.assert_array_equal(variant_model(plan, 0).loads[1], [0.0, 0.0, -7.0])


def test_grid_is_every_combination_last_parameter_fastest():
    plan = plan_sweep(tagged_chain(), ["gravity=1,2", "stiffness_scale=1,2,3"], chain=2)
    assert plan.variants == ((1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3))
    assert plan.tasks == ((0, 1), (2,), (3, 4), (5,))


@settings(max_examples=40, deadline=None)
@given(
    counts=st.lists(st.integers(1, 5), min_size=1, max_size=3),
    chain=st.integers(1, 6),
)
def test_tasks_cover_every_variant_once_along_the_last_axis(counts, chain):
    vary = [f"stiffness_scale={1}:{c}:{c}" if c > 1 else "stiffness_scale=1" for c in counts[:1]]
    vary += [
        f"load.{i + 1}=0:{c}:{c}" if c > 1 else f"load.{i + 1}=0" for i, c in enumerate(counts[1:])
    ]
    plan = plan_sweep(tagged_chain(), vary, chain=chain)
    flat = [v for task in plan.tasks for v in task]
    assert flat == list(range(len(plan.variants)))
    last = counts[-1]
    for task in plan.tasks:
        assert 1 <= len(task) <= chain
        assert task[0] // last == task[-1] // last  # never crosses into another run


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), samples=st.integers(1, 30))
def test_random_draws_stay_in_range_and_repeat_with_the_seed(seed, samples):
    vary = ["gravity=2:4:3", "load.2=5,7", "stiffness_scale=0.5:1.5:2"]
    plan = plan_sweep(tagged_chain(), vary, mode="random", samples=samples, seed=seed)
    again = plan_sweep(tagged_chain(), vary, mode="random", samples=samples, seed=seed)
    assert plan.variants == again.variants and len(plan.variants) == samples
    for g, load, k in plan.variants:
        assert 2 <= g <= 4 and load in (5, 7) and 0.5 <= k <= 1.5
    assert plan.tasks == tuple((i,) for i in range(samples))  # no warm start across draws


def test_random_sweep_needs_samples_and_a_seed():
    with pytest.raises(ModelError, match="a random sweep needs samples >= 1, got None"):
        plan_sweep(tagged_chain(), ["gravity=1:2:2"], mode="random")
    with pytest.raises(ModelError, match="a random sweep needs a seed"):
        plan_sweep(tagged_chain(), ["gravity=1:2:2"], mode="random", samples=3, seed=None)
