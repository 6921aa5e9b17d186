"""The builder, a model's copying operations and a session's edits are one operation each.

For the same arguments, good or bad, ``ModelBuilder.add_spring`` (then ``build``),
``Model.with_spring`` and ``Session.add_spring`` (then ``flush``) give the same
model or raise the same :class:`ModelError`; likewise for adding a particle,
fixing, releasing and setting or adding a load. The session's edits take every
keyword the builder takes. (The builder checks what each call is given at once
and the whole model when it is built, so each case here ends on the edit drawn.)
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from funicular import Behavior, Model, ModelBuilder, ModelError, Session
from funicular.examples import chain
from funicular.io.model_file import model_document

BASE = chain(4, rest_length=1.2)  # particles 0..4, springs 0..3
N = BASE.n_particles

index = st.one_of(st.integers(-1, N + 1), st.sampled_from([1.5, 2.0, "1", None, True, np.int64(3)]))
number = st.one_of(
    st.none(),
    st.floats(0.5, 1e3),
    st.sampled_from([0.0, -1.0, float("nan"), float("inf"), 1e300, "x", True]),
)
behavior = st.sampled_from(
    ["elastic", "tension_only", "compression_only", "slack", 0, 1, 2, 7, -1, True] + list(Behavior)
)
axes = st.one_of(
    st.booleans(),
    st.sampled_from(["x", "yz", "xyz", "w", "", [True, False, True], [1, 0, 0], [True], None]),
)
vector = st.one_of(
    st.lists(st.floats(-10, 10), min_size=3, max_size=3),
    st.sampled_from([[0, 0, float("nan")], [1, 2], "xyz", None, [1e308, 0, 0]]),
)
particles = st.one_of(index, st.lists(st.integers(-1, N), max_size=3))


def outcome(make):
    """The model ``make()`` gives (its document and arrays) or the error it raises."""
    try:
        model = make()
    except ModelError as exc:
        return ("error", str(exc))
    arrays = {
        k: (v.dtype.str, v.shape, v.tolist())
        for k, v in vars(model).items()
        if isinstance(v, np.ndarray) and not k.startswith("_")
    }
    return ("model", model_document(model), repr(arrays))


def three_ways(builder_edit, model_edit, session_edit):
    def by_builder():
        b = ModelBuilder.from_model(BASE)
        builder_edit(b)
        return b.build()

    def by_session():
        s = Session(BASE)
        session_edit(s)
        s.flush()
        return s.model

    return outcome(by_builder), outcome(lambda: model_edit(BASE)), outcome(by_session)


SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@SETTINGS
@given(
    i=index,
    j=index,
    stiffness=number,
    EA=number,
    rest_length=number,
    force_density=number,
    damping=st.one_of(st.just(0.0), number),
    behavior=behavior,
    group=st.sampled_from(["", "ribs", 3]),
)
def test_add_spring_is_one_operation(i, j, **options):
    if options["damping"] is None:
        options["damping"] = 0.0
    by_builder, by_model, by_session = three_ways(
        lambda b: b.add_spring(i, j, **options),
        lambda m: m.with_spring(i, j, **options),
        lambda s: s.add_spring(i, j, **options),
    )
    assert by_builder == by_model == by_session


def test_a_good_spring_is_the_same_spring_three_ways():
    options = {"EA": 300.0, "damping": 0.5, "behavior": Behavior.TENSION_ONLY, "group": "g"}
    by_builder, by_model, by_session = three_ways(
        lambda b: b.add_spring(0, 3, **options),
        lambda m: m.with_spring(0, 3, **options),
        lambda s: s.add_spring(0, 3, **options),
    )
    assert by_builder[0] == "model" and by_builder == by_model == by_session
    fd = three_ways(
        lambda b: b.add_spring(1, 3, force_density=2.0),
        lambda m: m.with_spring(1, 3, force_density=2.0),
        lambda s: s.add_spring(1, 3, force_density=2.0),
    )
    assert fd[0][0] == "model" and fd[0] == fd[1] == fd[2]


@SETTINGS
@given(position=vector, mass=number, fixed=axes, load=vector)
def test_add_particle_is_one_operation(position, mass, fixed, load):
    options = {"mass": 1.0 if mass is None else mass, "fixed": fixed, "load": load}
    by_builder, by_model, by_session = three_ways(
        lambda b: b.add_particle(position, **options),
        lambda m: m.with_particle(position, **options),
        lambda s: s.add_particle(position, **options),
    )
    assert by_builder == by_model == by_session


@SETTINGS
@given(which=particles, given_axes=axes, release=st.booleans())
def test_fix_and_release_are_one_operation(which, given_axes, release):
    if release:
        ways = (
            lambda b: b.release(which, given_axes),
            lambda m: m.with_released(which, given_axes),
            lambda s: s.release(which, given_axes),
        )
    else:
        ways = (
            lambda b: b.fix(which, given_axes),
            lambda m: m.with_fixed(which, given_axes),
            lambda s: s.fix(which, given_axes),
        )
    by_builder, by_model, by_session = three_ways(*ways)
    assert by_builder == by_model == by_session


@SETTINGS
@given(which=particles, force=vector, add=st.booleans())
def test_set_load_and_add_load_are_one_operation(which, force, add):
    # a sound load first, then the one drawn: added to it, or replacing it (the builder
    # checks the model once, when built: the drawn load is the last edit, as for the others)
    then = [0.5, -1.0, 2.0]
    if add:
        ways = (
            lambda b: (b.add_load(which, then), b.add_load(which, force)),
            lambda m: m.with_added_load(which, then).with_added_load(which, force),
            lambda s: (s.add_load(which, then), s.add_load(which, force)),
        )
    else:
        ways = (
            lambda b: (b.set_load(which, then), b.set_load(which, force)),
            lambda m: m.with_load(which, then).with_load(which, force),
            lambda s: (s.set_load(which, then), s.set_load(which, force)),
        )
    by_builder, by_model, by_session = three_ways(*ways)
    assert by_builder == by_model == by_session


@pytest.mark.parametrize(
    ("builder", "model", "session"),
    [
        ("add_spring", "with_spring", "add_spring"),
        ("add_particle", "with_particle", "add_particle"),
        ("fix", "with_fixed", "fix"),
        ("release", "with_released", "release"),
        ("set_load", "with_load", "set_load"),
        ("add_load", "with_added_load", "add_load"),
    ],
)
def test_the_three_take_the_same_arguments(builder, model, session):
    def arguments(method):
        return [
            (p.name, p.kind, p.default)
            for p in inspect.signature(method).parameters.values()
            if p.name != "self"
        ]

    expected = arguments(getattr(ModelBuilder, builder))
    assert arguments(getattr(Model, model)) == expected
    assert arguments(getattr(Session, session)) == expected
