"""The builder appends in amortised constant time, checks once, and builds a frozen model.

Building a net spring by spring must not copy the arrays on every call (that is
quadratic): the builder's arrays double when full, so the values moved by
growth stay below twice the values held, and the whole-model check runs once,
at ``build``. The model it gives, and every model made from one, holds
read-only arrays: nothing can change a model behind the back of a session's
history or a solver's structure.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from funicular import Model, ModelBuilder, solve
from funicular import _model_checks as checks
from funicular.errors import ModelError
from funicular.examples import chain, grid
from funicular.model import FrozenModelError

SPRINGS = 200_000


def _values(model: Model) -> int:
    """How many values a model's per-item arrays hold."""
    return sum(v.size for v in vars(model).values() if isinstance(v, np.ndarray))


def test_two_hundred_thousand_springs_are_appended_with_a_bounded_number_of_copies(monkeypatch):
    calls = []
    monkeypatch.setattr(
        "funicular.model.check_model", lambda m: (calls.append(m), checks.check_model(m))[1]
    )
    b = ModelBuilder()
    side = 317  # 317 × 317 particles: 2 · 317 · 316 = 200 344 springs along the rows and columns
    for r in range(side):
        for c in range(side):
            b.add_particle([c, r, 0.0], mass=0.1, fixed=(r, c) in ((0, 0), (side - 1, side - 1)))
    copied_by_particles = b.copied
    for r in range(side):
        for c in range(side):
            i = r * side + c
            if c + 1 < side:
                b.add_spring(i, i + 1, stiffness=100.0)
            if r + 1 < side:
                b.add_spring(i, i + side, stiffness=100.0)
    assert calls == []  # no whole-model check while appending
    model = b.build()
    assert len(calls) == 1  # ... and one when built
    assert model.n_springs == 2 * side * (side - 1) >= SPRINGS
    # doubling: the values moved by growth are fewer than twice the values held (each value
    # is moved at most about twice on average), where copying on each append moves m²/2
    assert b.copied < 2 * _values(model)
    assert copied_by_particles < 2 * 10 * side * side  # 10 values per particle


def test_appends_after_the_room_is_reserved_move_nothing():
    b = ModelBuilder()
    for i in range(1024):  # a power of two: the arrays are exactly full
        b.add_particle([float(i), 0.0, 0.0])
    moved = b.copied
    b.add_particle([0.0, 1.0, 0.0])  # one growth: every column doubles once
    grown = b.copied - moved
    assert grown == 1024 * (3 + 1 + 3 + 3)
    for i in range(1023):
        b.add_particle([float(i), 2.0, 0.0])
    assert b.copied - moved == grown  # the room doubled: none of these moved anything


def test_a_built_model_holds_read_only_arrays():
    b = ModelBuilder()
    a = b.add_particle([0, 0, 0], mass=0.0, fixed=True)
    c = b.add_particle([1, 0, -1], load=[0.0, 0.0, -1.0])
    b.add_spring(a, c, stiffness=10.0, group="hanger")
    model = b.build()
    arrays = {k: v for k, v in vars(model).items() if isinstance(v, np.ndarray)}
    assert {"positions", "masses", "fixed", "loads", "springs_ends", "gravity"} <= set(arrays)
    for name, values in arrays.items():
        assert not values.flags.writeable, name
    with pytest.raises(ValueError, match="read-only"):
        model.positions[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        model.springs_rest_lengths[:] = 2.0
    # the builder goes on unchanged by the build, and its next model is a new one
    b.fix(c, "x")
    assert model.fixed[c].tolist() == [False, False, False]
    assert b.build().fixed[c].tolist() == [True, False, False]


@pytest.mark.parametrize(
    "made",
    [
        lambda: chain(4),
        lambda: Model(positions=[[0, 0, 0], [1, 0, 0]], springs_ends=[[0, 1]], springs_EA=[5.0]),
        lambda: chain(4).with_spring(0, 2, stiffness=1.0),
        lambda: chain(4).with_particle([0, 1, 0]),
        lambda: chain(4).without_particle(2),
        lambda: chain(4).subdivided(1, 3),
        lambda: chain(4).select_springs([0, 1]),
        lambda: chain(4).with_fixed(2, "x").with_released(0, "z"),
        lambda: chain(4).with_load(2, [1, 0, 0]).with_added_load([1, 2], [0, 0, -1]),
        lambda: chain(4).replace(springs_damping=1.0),
        lambda: chain(4).copy(),
        lambda: copy.deepcopy(chain(4)),
        lambda: pickle.loads(pickle.dumps(chain(4))),
        lambda: ModelBuilder.from_model(grid(4, inset=1)).build(),
    ],
)
def test_every_way_of_making_a_model_gives_read_only_arrays(made):
    model = made()
    for name, values in vars(model).items():
        if isinstance(values, np.ndarray):
            assert not values.flags.writeable, name


def test_an_array_handed_to_a_model_is_kept_as_a_read_only_copy():
    mine = chain(3).positions + 1.0
    model = chain(3).replace(positions=mine)
    assert not model.positions.flags.writeable and mine.flags.writeable
    mine[0] = 99.0  # the caller's array stays theirs
    assert model.positions[0, 0] != 99.0


@pytest.mark.parametrize(
    "name, value",
    [
        ("masses", np.ones(5)),
        ("positions", np.zeros((5, 3))),
        ("springs_stiffness", 2.0),
        ("gravity", [0.0, 0.0, -1.0]),
        ("name", "renamed"),
        ("faces", []),
        ("anything_new", 1),
    ],
)
def test_a_built_model_refuses_reassignment_and_points_at_replace(name, value):
    model = chain(4)
    before = {k: v for k, v in vars(model).items()}
    with pytest.raises(FrozenModelError) as error:
        setattr(model, name, value)
    assert str(error.value) == (
        f"a Model is frozen: its attribute {name!r} cannot be reassigned; "
        f"make a new model with model.replace({name}=...)"
    )
    assert isinstance(error.value, ModelError) and isinstance(error.value, AttributeError)
    after = vars(model)  # nothing changed
    assert after.keys() == before.keys() and all(after[k] is v for k, v in before.items())
    with pytest.raises(FrozenModelError, match="cannot be deleted"):
        del model.masses
    assert model.copy().masses is model.masses  # copies share the frozen arrays


def test_copying_operations_leave_the_model_they_came_from_as_it_was():
    model = chain(4)
    before = {k: v.copy() for k, v in vars(model).items() if isinstance(v, np.ndarray)}
    model.with_fixed(2).with_load(1, [0, 0, -3]).with_added_load(1, [0, 0, -3])
    model.replace(springs_stiffness=5.0)
    for name, values in before.items():
        np.testing.assert_array_equal(getattr(model, name), values)


def test_set_load_replaces_and_add_load_adds_in_the_builder_and_the_model():
    b = ModelBuilder()
    i = b.add_particle([0, 0, 0], load=[1.0, 0.0, 0.0])
    b.add_load(i, [0.0, 0.0, -2.0])
    assert b.build().loads[i].tolist() == [1.0, 0.0, -2.0]
    b.set_load(i, [0.0, 0.0, -5.0])
    model = b.build()
    assert model.loads[i].tolist() == [0.0, 0.0, -5.0]
    assert model.with_added_load(i, [1.0, 0, 0]).loads[i].tolist() == [1.0, 0.0, -5.0]
    assert model.with_load(i, [1.0, 0, 0]).loads[i].tolist() == [1.0, 0.0, 0.0]


def test_a_thirty_by_thirty_net_built_item_by_item_solves_as_the_array_built_one():
    n = 30
    b = ModelBuilder(name="30 x 30 net")
    ids = {}
    for r in range(n):
        for c in range(n):
            corner = r in (0, n - 1) and c in (0, n - 1)
            ids[r, c] = b.add_particle([c * 1.0, r * 1.0, 0.0], mass=0.05, fixed=corner)
    for (r, c), i in ids.items():
        for nb in ((r, c + 1), (r + 1, c)):
            if nb in ids:
                b.add_spring(i, ids[nb], stiffness=500.0, rest_length=0.9)
    model = b.build()
    ends = model.springs_ends
    arrays = Model(
        positions=np.array(model.positions),
        masses=np.full(n * n, 0.05),
        fixed=np.array(model.fixed),
        springs_ends=np.array(ends),
        springs_stiffness=np.full(len(ends), 500.0),
        springs_rest_lengths=np.full(len(ends), 0.9),
    )
    result, expected = solve(model), solve(arrays)
    assert result.converged
    np.testing.assert_array_equal(result.positions, expected.positions)
    total = result.reactions.sum(axis=0) + model.external_forces.sum(axis=0)
    assert np.abs(total).max() < 1e-8 * np.abs(model.external_forces).sum()
    assert result.forces.shape == (2 * n * (n - 1),) and (result.forces > 0).all()
