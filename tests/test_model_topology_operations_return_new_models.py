"""Model.without_particle, with_spring, with_particle, select_springs and subdivided return new,
valid models and leave the original as it was; the pieces of a subdivided spring add up to it."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import Model, ModelError
from funicular.examples import grid
from funicular.io.model_file import model_document


def edges(model):
    """The springs as sets of end positions: what an index shift must not change."""
    x = model.positions
    return sorted(tuple(sorted((tuple(x[a]), tuple(x[b])))) for a, b in model.springs_ends.tolist())


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 15))
def test_without_particle_drops_it_and_its_springs_and_shifts_the_rest(i):
    model = grid(4, inset=1)
    before = model_document(model)
    out = model.without_particle(i)
    out.validate()
    assert model_document(model) == before
    assert out.n_particles == model.n_particles - 1
    kept = ~(model.springs_ends == i).any(axis=1)
    assert out.n_springs == int(kept.sum())
    gone = tuple(model.positions[i])
    expected = [e for e in edges(model) if gone not in e]
    assert edges(out) == expected
    np.testing.assert_array_equal(out.masses, np.delete(model.masses, i))
    np.testing.assert_array_equal(out.springs_rest_lengths, model.springs_rest_lengths[kept])
    assert all(i_ < out.n_particles for f in out.faces for i_ in f)
    assert len(out.faces) == sum(i not in f for f in model.faces)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.booleans(), min_size=24, max_size=24))
def test_select_springs_by_mask_or_indices_keeps_exactly_those(mask):
    model = grid(4, inset=1)
    assert model.n_springs == 24
    by_mask = model.select_springs(np.array(mask))
    by_index = model.select_springs(np.flatnonzero(mask).tolist())
    for out in (by_mask, by_index):
        out.validate()
        np.testing.assert_array_equal(out.springs_ends, model.springs_ends[np.array(mask)])
        np.testing.assert_array_equal(out.springs_k, model.springs_k[np.array(mask)])
        np.testing.assert_array_equal(out.positions, model.positions)
    assert model.n_springs == 24


def test_with_spring_and_with_particle_append_and_copy():
    model = grid(3, inset=0)
    out = model.with_spring(0, 4, stiffness=7.0, damping=0.5, behavior="tension_only", group="d")
    assert out.n_springs == model.n_springs + 1 and model.n_springs == 12
    assert out.springs_ends[-1].tolist() == [0, 4]
    assert out.springs_rest_lengths[-1] == pytest.approx(np.sqrt(2))
    assert (out.springs_damping[-1], out.springs_groups[-1]) == (0.5, "d")
    more = out.with_particle([5.0, 5.0, 0.0], mass=2.0, fixed="z")
    assert more.n_particles == 10 and more.fixed[-1].tolist() == [False, False, True]
    with pytest.raises(ValueError, match="read-only"):  # nothing writes into a shared array
        more.positions[0] = 99.0
    assert out.positions[0, 0] != 99.0 and model.positions[0, 0] != 99.0


@settings(max_examples=40, deadline=None)
@given(
    st.integers(0, 11),
    st.integers(2, 6),
    st.floats(0.0, 2.0),
    st.booleans(),
    st.one_of(st.just(0.0), st.floats(1e-3, 5.0)),
)
def test_pieces_in_series_add_up_to_the_spring(s, n, mass, use_ea, damping):
    model = grid(3, inset=0, stiffness=300.0)
    k, ea = model.springs_stiffness.copy(), model.springs_EA.copy()
    if use_ea:
        ea[s], k[s] = 450.0, np.nan
    c, groups = model.springs_damping.copy(), model.springs_groups.copy()
    c[s], groups[s] = damping, "rib"
    model = model.replace(
        springs_stiffness=k, springs_EA=ea, springs_damping=c, springs_groups=groups
    )
    out = model.subdivided(s, n, mass=mass)
    out.validate()
    pieces = [s, *range(model.n_springs, model.n_springs + n - 1)]
    assert out.n_springs == model.n_springs + n - 1
    assert out.n_particles == model.n_particles + n - 1
    # in series: lengths add, compliances add (1/k), dashpot compliances add (1/c)
    rest = out.springs_rest_lengths[pieces]
    assert rest.sum() == pytest.approx(model.springs_rest_lengths[s])
    k = out.springs_k[pieces]
    assert 1 / np.sum(1 / k) == pytest.approx(model.springs_k[s])
    c = out.springs_damping[pieces]
    if damping > 0:
        assert 1 / np.sum(1 / c) == pytest.approx(damping)
    else:
        assert not c.any()
    assert out.masses.sum() == pytest.approx(model.masses.sum() + (n - 1) * mass)
    assert set(out.springs_groups[pieces]) == {"rib"}
    a, b = model.springs_ends[s]
    chain = out.springs_ends[pieces]
    assert chain[0, 0] == a and chain[-1, 1] == b
    assert (chain[1:, 0] == chain[:-1, 1]).all()
    # the new particles lie evenly along the spring
    x = out.positions[chain[:, 0]]
    np.testing.assert_allclose(np.diff(x, axis=0), np.diff(x, axis=0)[:1].repeat(n - 1, 0))
    assert model.n_springs == 12  # unchanged


BAD = [
    (lambda m: m.without_particle(9), "particle 9 does not exist (the model has 9 particles)"),
    (lambda m: m.select_springs([0, 0]), "select_springs: a spring is selected more than once"),
    (lambda m: m.select_springs([12]), "spring 12 does not exist (the model has 12 springs)"),
    (
        lambda m: m.select_springs(np.ones(3, bool)),
        "select_springs: the mask must have shape (12,), got (3,)",
    ),
    (lambda m: m.subdivided(12), "spring 12 does not exist (the model has 12 springs)"),
    (lambda m: m.subdivided(0, 1), "spring 0: subdivide into an integer n >= 2 pieces, got 1"),
    (
        lambda m: m.subdivided(0, 2, mass=-1.0),
        "spring 0: the new particles' mass must be >= 0, got -1.0",
    ),
    (
        lambda m: m.subdivided(0, 3, points=[[0, 0, 0]]),
        "spring 0: points must be 2 rows of 3 finite numbers, got shape (1, 3)",
    ),
    (
        lambda m: m.with_spring(0, 1, stiffness=1.0),
        "spring 12 duplicates spring 0: both join particles 0 and 1",
    ),
]


@pytest.mark.parametrize(("operation", "message"), BAD)
def test_bad_operations_name_the_item_and_change_nothing(operation, message):
    model = grid(3, inset=0)
    before = model_document(model)
    with pytest.raises(ModelError) as caught:
        operation(model)
    assert str(caught.value) == message
    assert model_document(model) == before


def test_an_empty_model_has_nothing_to_remove():
    with pytest.raises(
        ModelError, match=r"^particle 0 does not exist \(the model has 0 particles\)$"
    ):
        Model().without_particle(0)
