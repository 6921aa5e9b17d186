"""Every built-in example reaches equilibrium from its builder's start, to 1e-9."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from funicular import solve
from funicular.analysis import reactions_balance
from funicular.errors import ModelError
from funicular.examples import EXAMPLES, build, parameters

CASES = [(name, {}) for name in EXAMPLES] + [
    ("three-bar", {"cd_extra_length": 0.001}),
    ("cone-dome", {"shape": "cone"}),
    ("cathedral", {"longitudinal": True, "towers": True}),
    ("grid-25", {"stiffness": 100.0}),
]


@pytest.mark.parametrize(("name", "params"), CASES, ids=[f"{n}{p or ''}" for n, p in CASES])
def test_example_converges_to_1e9_and_reactions_balance(name, params):
    model = build(name, **params)
    result = solve(model, tolerance=1e-9)
    assert result.converged, (name, params, result.reason, result.history)
    assert result.relative_residual <= 1e-9
    assert result.stable, result.stability
    assert reactions_balance(model, result.positions) < 1e-9


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_build_accepts_every_builder_parameter(name):
    builder = EXAMPLES[name][0]
    defaults = {p: d for p, (d, _) in parameters(name).items()}
    assert set(defaults) == set(inspect.signature(builder).parameters)
    explicit = build(name, **defaults)
    implicit = build(name)
    assert np.array_equal(explicit.positions, implicit.positions)
    assert np.array_equal(explicit.springs_ends, implicit.springs_ends)
    assert np.allclose(explicit.springs_rest_lengths, implicit.springs_rest_lengths)


def test_unknown_example_and_parameter_are_named():
    with pytest.raises(ModelError, match="unknown example 'grid-99'; the examples are: "):
        build("grid-99")
    with pytest.raises(ModelError, match="example 'chains' has no parameter 'k'; its parameters"):
        build("chains", k=3.0)


def test_planar_examples_restrain_the_out_of_plane_axis():
    for name in ("chain-40", "catenary-7", "chains", "three-bar"):
        model = build(name)
        assert np.ptp(model.positions[:, 1]) == 0.0
        assert model.fixed[:, 1].all(), name


def test_grid25_is_the_26_by_26_grid_supported_four_squares_in():
    model = build("grid-25")
    assert model.n_particles == 26 * 26
    rows, cols = np.divmod(np.flatnonzero(model.fixed.all(axis=1)), 26)
    pairs = sorted(zip(rows.tolist(), cols.tolist(), strict=True))
    assert pairs == [(4, 4), (4, 21), (21, 4), (21, 21)]


def test_chain40_has_forty_masses():
    model = build("chain-40")
    assert int((model.masses > 0).sum()) == 40
