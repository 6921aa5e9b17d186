"""Hypothesis: any sequence of edits, good or bad, leaves a valid model and a matching state,
and replaying the edits that applied gives the same model."""

import numpy as np
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from funicular import ModelError
from funicular.examples import grid
from funicular.io.model_file import model_document
from funicular.session import Session

index = st.integers(min_value=-2, max_value=20)
edit = st.one_of(
    st.tuples(st.just("add_particle"), st.floats(-3, 3), st.floats(-3, 3), st.booleans()),
    st.tuples(st.just("remove_particle"), index),
    st.tuples(st.just("add_spring"), index, index),
    st.tuples(st.just("remove_spring"), index),
    st.tuples(st.just("subdivide_spring"), index),
    st.tuples(st.just("fix"), index, st.sampled_from(["x", "yz", True])),
    st.tuples(st.just("release"), index, st.sampled_from(["z", True])),
    st.tuples(st.just("move_support"), index, st.floats(-1, 1)),
    st.tuples(st.just("set_rest_lengths"), st.floats(0.5, 1.5), st.one_of(st.none(), index)),
    st.tuples(st.just("undo")),
    st.tuples(st.just("redo")),
    st.tuples(st.just("set_load"), index, st.floats(-2, 0)),
    st.tuples(st.just("drag_support"), index, st.floats(-1, 1)),
    st.tuples(st.just("step"), st.integers(0, 2)),
)


def apply(session, op):
    name, *args = op
    if name == "add_particle":
        return session.add_particle([args[0], args[1], 0.5], fixed=args[2])
    if name == "add_spring":
        return session.add_spring(args[0], args[1], stiffness=200.0)
    if name == "fix":
        return session.fix(args[0], args[1])
    if name == "release":
        return session.release(args[0], args[1])
    if name == "move_support":
        return session.move_support(args[0], [1.0, 1.0, args[1]])
    if name == "set_rest_lengths":
        springs = None if args[1] is None else [args[1]]
        return session.set_rest_lengths(scale=args[0], springs=springs)
    if name == "set_load":
        return session.set_load(args[0], [0.0, 0.0, args[1]])
    if name == "drag_support":
        return session.drag_support(args[0], [1.0, 1.0, args[1]], 0.03)
    if name == "step":
        return session.step(args[0])
    return getattr(session, name)(*args)


def check(session):
    model = session.model
    model.validate()
    n, m = model.n_particles, model.n_springs
    assert session.state.positions.shape == (n, 3) == session.state.velocities.shape
    assert (
        np.isfinite(session.state.positions).all() and np.isfinite(session.state.velocities).all()
    )
    assert ((model.springs_ends >= 0) & (model.springs_ends < n)).all()
    for array in (model.springs_stiffness, model.springs_rest_lengths, model.springs_groups):
        assert len(array) == m
    assert session.structure.matches(model.springs_ends, model.fixed)
    # supports sit where the model says, but for those on their way along a drag
    held = model.fixed.copy()
    held[list(session.moving_supports)] = False
    assert np.array_equal(
        np.where(held, session.state.positions, 0.0),
        np.where(held, model.positions, 0.0),
    )


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(edit, min_size=1, max_size=25))
@example(ops=[("drag_support", 5, 1.0), ("step", 1)])  # a step taken mid-drag
def test_random_edit_sequences_never_corrupt_the_model(ops):
    session = Session(grid(4, inset=1, stiffness=500.0), dt=0.02, drag=1.0, journal=True)
    for op in ops:
        version, pending = session.model_version, session.pending
        try:
            apply(session, op)
        except ModelError:
            assert session.pending == pending and session.model_version == version
        if op[0] == "step":
            check(session)
    session.flush()
    assert session.pending == 0
    check(session)
    session.step(2)  # longer than a drag: every dragged support has arrived
    assert session.moving_supports == ()
    check(session)
    # the applied edits, replayed on the initial model without stepping, give the same model
    assert model_document(session.replay()) == model_document(session.model)
