"""Handing the spring table out as element sets per kind changes no number.

Springs and force-density members share the model's spring table; the element sets
are views of its rows per kind. Put back together in the table's order they are the
arrays the spring kernels took before (bit for bit), each kind's member forces are the
table's forces at its rows, the reactions are those of the whole table, and a spring's
file attributes are its own law.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import ModelBuilder
from funicular.analysis import particles_reactions, springs_forces
from funicular.assembly import (
    particles_spring_forces,
    springs_axial_forces,
    springs_of,
    springs_vectors,
)
from funicular.elements import axial_part, element_sets
from funicular.io.exporters import prepare, spring_law


def mixed_chain(laws: list[int], seed: int):
    """A chain whose spring s is given by k (0), EA (1) or a force density (2)."""
    rng = np.random.default_rng(seed)
    b = ModelBuilder()
    n = len(laws) + 1
    for i in range(n):
        b.add_particle([i, 0.1 * rng.normal(), 0.1 * rng.normal()], fixed=i in (0, n - 1))
    for s, law in enumerate(laws):
        value = float(rng.uniform(1, 100))
        if law == 0:
            b.add_spring(s, s + 1, stiffness=value, behavior=int(rng.integers(0, 3)))
        elif law == 1:
            b.add_spring(s, s + 1, EA=value, rest_length=float(rng.uniform(0.5, 1.5)))
        else:
            b.add_spring(s, s + 1, force_density=value)
    return b.build()


laws = st.lists(st.integers(0, 2), min_size=1, max_size=12)


@given(laws=laws, seed=st.integers(0, 2**32 - 1))
@settings(max_examples=60, deadline=None)
def test_the_sets_put_back_together_are_the_spring_table_bit_for_bit(laws, seed):
    model = mixed_chain(laws, seed)
    sets = element_sets(model)
    assert [s.kind for s in sets] == [
        kind
        for kind, present in (("spring", 0 in laws or 1 in laws), ("force_density", 2 in laws))
        if present
    ]
    table, before = axial_part(sets, model.n_springs), springs_of(model)
    for name, value in zip(table._fields, table, strict=True):
        old = getattr(before, name)
        assert value.dtype == old.dtype and value.tobytes() == old.tobytes(), name


@given(laws=laws, seed=st.integers(0, 2**32 - 1))
@settings(max_examples=40, deadline=None)
def test_member_forces_and_reactions_are_the_whole_tables(laws, seed):
    model = mixed_chain(laws, seed)
    x = model.positions + np.random.default_rng(seed).normal(size=model.positions.shape) * 0.05
    d, lengths = springs_vectors(x, model.springs_ends)
    axial = springs_axial_forces(lengths, springs_of(model))[0]
    assert springs_forces(model, x).tobytes() == axial.tobytes()
    internal = particles_spring_forces(model.n_particles, model.springs_ends, d, lengths, axial)
    expected = np.where(model.fixed, -(internal + model.external_forces), 0.0)
    assert particles_reactions(model, x).tobytes() == expected.tobytes()


@given(laws=laws, seed=st.integers(0, 2**32 - 1), standing=st.booleans())
@settings(max_examples=30, deadline=None)
def test_each_spring_exports_its_own_law(laws, seed, standing):
    model = mixed_chain(laws, seed)
    data = prepare(model, model.positions, standing=standing)
    for s, law in enumerate(laws):
        if law == 2:
            q = model.springs_force_density[s] * (-1 if standing else 1)
            expected = [("force_density", q)]
        else:
            given_by = (
                ("stiffness", model.springs_stiffness[s])
                if law == 0
                else (
                    "EA",
                    model.springs_EA[s],
                )
            )
            expected = [("rest_length", data.rest_lengths[s]), given_by]
        assert spring_law(data, s) == expected
