"""The paper's remedies for compression: cables, removal, subdivision, mesh pattern."""

import numpy as np
import pytest

from funicular import Model, solve
from funicular.examples import build
from funicular.model import TENSION_ONLY
from funicular.statics.remedies import (
    Remedy,
    mesh_pattern,
    remove_compression,
    solve_tension_only,
    subdivide_compression,
    tension_only,
)


def test_tension_only_resolve_of_grid25_and_gridshell_leaves_no_compression():
    for name in ("grid-25", "gridshell"):
        model = build(name)
        remedy = solve_tension_only(model)
        assert remedy.converged
        forces = remedy.result.forces
        assert remedy.after["compression"] == 0 and not np.any(forces < 0)
        assert np.all(remedy.model.springs_behavior == TENSION_ONLY)
        assert remedy.changed == np.flatnonzero(forces == 0).tolist()
        assert remedy.before["springs"] == remedy.after["springs"] == model.n_springs
    # the gridshell's soft elastic form has compression members; as cables they go slack
    assert remedy.before["compression"] > 0 and remedy.after["slack"] > 0
    assert remedy.after["height"] != remedy.before["height"]


def test_tension_only_is_a_transform_of_a_copy():
    model = build("gridshell")
    cables = tension_only(model)
    assert np.all(cables.springs_behavior == TENSION_ONLY)
    assert not np.any(model.springs_behavior == TENSION_ONLY)


def test_removing_compression_members_until_none_remains():
    model = build("gridshell")
    first = solve(model)
    remedy = remove_compression(model, before=first)
    assert remedy.converged and remedy.after["compression"] == 0
    assert set(np.flatnonzero(first.forces < 0).tolist()) <= set(remedy.changed)
    assert remedy.model.n_springs == model.n_springs - len(remedy.changed)
    assert remedy.needed == [] and remedy.history[0]["round"] == 1
    assert "no compression member left" in remedy.reason


def test_removal_that_would_leave_a_mechanism_names_the_members_needed():
    # a mass standing on a post (its only support, on rollers sideways) and hanging from a cable
    m = Model(
        positions=[[0, 0, 0], [0, 0, 1], [1, 0, 2], [1, 0, 1.5]],
        masses=[0, 1, 0, 1],
        fixed=[[1, 1, 1], [1, 1, 0], [1, 1, 1], [0, 1, 0]],
        springs_ends=[[0, 1], [2, 3]],
        springs_stiffness=[1e4, 1e4],
    )
    remedy = remove_compression(m)
    assert remedy.needed == [0]
    assert "mechanism" in remedy.reason and "0 are needed" in remedy.reason
    assert remedy.model.n_springs == 2


def test_subdivision_removes_compression_members_one_by_one():
    model = build("gridshell")
    first = solve(model)
    n_compressed = int(np.sum(first.forces < 0))
    remedy = subdivide_compression(model, before=first)
    assert remedy.converged and remedy.after["compression"] == 0
    assert remedy.rounds == len(remedy.history) >= 1
    # one member per round, the most compressed one first, each a member of the original
    assert [h["round"] for h in remedy.history] == list(range(1, remedy.rounds + 1))
    assert remedy.history[0]["subdivided"] == int(np.argmin(first.forces))
    assert all(0 <= h["subdivided"] < model.n_springs for h in remedy.history)
    assert remedy.history[-1]["compression"] == 0
    # each subdivision adds a particle and a spring
    assert remedy.model.n_particles == model.n_particles + remedy.rounds
    assert remedy.model.n_springs == model.n_springs + remedy.rounds
    assert n_compressed > 0


def test_mesh_pattern_flags_particles_with_more_than_three_springs():
    chains = mesh_pattern(build("chains"))
    assert chains["flagged"] == [] and set(chains["degrees"]) == {2, 3}
    grid = build("grid-25", n=6, inset=1)
    flagged = mesh_pattern(grid)["flagged"]
    degree = np.bincount(grid.springs_ends.ravel(), minlength=grid.n_particles)
    free = ~grid.fixed.all(axis=1)
    assert flagged == np.flatnonzero(free & (degree == 4)).tolist()


def test_members_whose_removal_finds_no_equilibrium_are_put_back():
    model = build("gridshell")
    first = solve(model)
    compressed = np.flatnonzero(first.forces < 0).tolist()
    # one iteration allowed after the first solve: too few for any removal to find its
    # equilibrium (the solver refuses a bound of zero)
    remedy = remove_compression(model, before=first, max_iterations=1)
    assert remedy.needed == compressed and remedy.changed == []
    assert remedy.history[0]["restored"] == compressed
    assert remedy.model.n_springs == model.n_springs
    assert "needed against a mechanism" in remedy.reason


def test_a_remedy_is_built_with_keywords_only():
    model = build("three-bar", cd_extra_length=0.01)
    remedy = solve_tension_only(model)
    fields = ["model", "result", "before", "after", "changed", "needed", "rounds", "converged"]
    fields += ["reason", "history"]
    with pytest.raises(TypeError, match="takes 1 positional argument but 11 were given"):
        Remedy(*(getattr(remedy, f) for f in fields))
    again = Remedy(**{f: getattr(remedy, f) for f in fields})
    assert again == remedy and vars(again).keys() == set(fields)
