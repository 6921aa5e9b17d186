"""The generated nets to draw from: the counts, spacing and supports asked, no stress.

Moved with the builders from the live viewer's drawing into :mod:`funicular.examples.nets`;
a size that is no whole count or finite length is refused with the builders' message,
and a count that would make a net of more than a million particles is refused too.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular.analysis import springs_forces
from funicular.errors import ModelError
from funicular.examples.nets import chain_net, grid_net, net, radial_net


@given(st.integers(2, 12), st.integers(2, 12), st.floats(0.1, 5.0))
@settings(max_examples=25, deadline=None)
def test_grid_has_the_counts_and_spacing_asked_and_starts_unstressed(nx, ny, spacing):
    m = grid_net(nx, ny, spacing)
    assert (m.n_particles, m.n_springs) == (nx * ny, ny * (nx - 1) + nx * (ny - 1))
    lengths = np.linalg.norm(np.diff(m.positions[m.springs_ends], axis=1)[:, 0], axis=1)
    np.testing.assert_allclose(lengths, spacing)
    np.testing.assert_allclose(springs_forces(m, m.positions), 0.0, atol=1e-9)
    assert not m.fixed.any()


def test_grid_supports_are_its_corners_or_its_boundary():
    corners = grid_net(10, 10, supports="corners")
    assert np.flatnonzero(corners.fixed.all(axis=1)).tolist() == [0, 9, 90, 99]
    edges = grid_net(4, 3, supports="edges")
    assert int(edges.fixed.all(axis=1).sum()) == 2 * 4 + 2 * 3 - 4


def test_radial_net_rings_lie_on_circles_and_outer_ring_is_supported():
    m = radial_net(3, 8, 6.0)
    r = np.linalg.norm(m.positions[:, :2], axis=1)
    np.testing.assert_allclose(r[1:].reshape(3, 8), [[2.0] * 8, [4.0] * 8, [6.0] * 8])
    assert np.flatnonzero(m.fixed.all(axis=1)).tolist() == list(range(17, 25))
    assert m.n_springs == 3 * 8 + 3 * 8  # spokes, rings


def test_chain_spans_what_it_is_told_between_two_supports():
    m = chain_net(5, 8.0)
    assert m.positions[-1].tolist() == [8.0, 0.0, 0.0]
    assert np.flatnonzero(m.fixed.all(axis=1)).tolist() == [0, 5]


@pytest.mark.parametrize(
    ("builder", "params", "message"),
    [
        (grid_net, {"nx": float("nan")}, r"^grid: nx must be an integer >= 2, got nan$"),
        (grid_net, {"ny": float("inf")}, r"^grid: ny must be an integer >= 2, got inf$"),
        (grid_net, {"nx": True}, r"^grid: nx must be an integer >= 2, got True$"),
        (grid_net, {"nx": 1e9}, r"^the example would have 10,000,000,000 particles and "),
        (radial_net, {"spokes": 10**6}, r"^the example would have 5,000,001 particles and "),
        (chain_net, {"n": 10**7}, r"^the example would have 10,000,001 particles and "),
        (grid_net, {"spacing": 10**400}, r"^grid: spacing must be a finite number > 0, got 1000"),
        (chain_net, {"span": "8"}, r"^chain: span must be a finite number > 0, got '8'$"),
    ],
)
def test_sizes_that_are_no_count_or_too_large_are_refused_by_name(builder, params, message):
    with pytest.raises(ModelError, match=message):
        builder(**params)


def test_net_makes_each_kind_it_names():
    assert net("grid", nx=3, ny=2).n_particles == 6
    assert net("radial", rings=1, spokes=3).n_particles == 4
    assert net("chain", n=2).n_particles == 3
    assert net("empty").n_particles == 0
