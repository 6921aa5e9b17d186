"""Combined hanging chains (paper, Fig. 3): three springs per junction, a unique form."""

from __future__ import annotations

import numpy as np

from funicular import solve
from funicular.examples import build


def _degrees(model):
    return np.bincount(model.springs_ends.ravel(), minlength=model.n_particles)


def test_every_interior_junction_has_exactly_three_springs():
    model = build("chains")
    free = ~model.fixed[:, 2]
    degree = _degrees(model)[free]
    assert set(degree.tolist()) == {2, 3}
    assert int((degree == 3).sum()) == 2  # the two junctions J1, J2
    # every junction joins three different chains (spring groups)
    for junction in np.flatnonzero(free)[degree == 3]:
        touching = (model.springs_ends == junction).any(axis=1)
        assert len(set(model.springs_groups[touching].tolist())) == 3


def test_form_does_not_depend_on_stiffness_once_stiff():
    forms = {}
    for k in (1e5, 1e6, 1e7):
        result = solve(build("chains", stiffness=k))
        assert result.converged and result.stable
        forms[k] = result.positions
    span = 12.0
    d1 = np.abs(forms[1e5] - forms[1e7]).max() / span
    d2 = np.abs(forms[1e6] - forms[1e7]).max() / span
    assert d2 < 1e-3  # the inextensible form, to within the springs' stretch
    assert d2 < 0.15 * d1  # the difference shrinks like 1/k


def test_the_form_is_unique_from_a_different_start():
    model = build("chains")
    first = solve(model)
    rng = np.random.default_rng(3)
    start = model.positions.copy()
    free = ~model.fixed[:, 2]
    start[free, 0] += rng.normal(0.0, 0.5, free.sum())
    start[free, 2] -= rng.uniform(0.0, 3.0, free.sum())
    second = solve(model, warm_start=start)
    assert second.converged and second.stable
    assert np.abs(first.positions - second.positions).max() < 1e-8 * 12.0
