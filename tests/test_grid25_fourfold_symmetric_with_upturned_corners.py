"""grid-25 (paper, Fig. 7): symmetry, upturned corners and the tension / compression count."""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from funicular.analysis import standing_positions
from funicular.examples import build

N = 26


@pytest.fixture(scope="module")
def default_form():
    model = build("grid-25")
    return model, solve(model)


def _grid(values):
    return values.reshape(N, N, *values.shape[1:])


def test_the_hanging_grid_is_fourfold_symmetric(default_form):
    model, result = default_form
    assert result.converged
    centre = model.positions[:, :2].mean(axis=0)
    x = _grid(result.positions - np.r_[centre, 0.0])
    tol = 1e-7 * 25.0
    # mirror in x, mirror in y, and the diagonal swap
    assert np.abs(x[::-1, :, 0] + x[:, :, 0]).max() < tol
    assert np.abs(x[::-1, :, 2] - x[:, :, 2]).max() < tol
    assert np.abs(x[:, ::-1, 1] + x[:, :, 1]).max() < tol
    assert np.abs(x.transpose(1, 0, 2)[:, :, [1, 0, 2]] - x).max() < tol


def test_the_standing_corners_rise_above_the_supports(default_form):
    model, result = default_form
    up = _grid(standing_positions(model, result.positions))
    support_level = up[4, 4, 2]
    corners = up[[0, 0, -1, -1], [0, -1, 0, -1], 2]
    centre = up[12:14, 12:14, 2].mean()
    assert np.all(corners > support_level + 1.0)
    assert centre > support_level + 1.0  # and the shell itself rises between the supports
    # the free edges stand up too: every edge particle is above the supports
    edges = np.concatenate([up[0, :, 2], up[-1, :, 2], up[:, 0, 2], up[:, -1, 2]])
    assert np.all(edges > support_level)


def test_default_stiff_grid_hangs_in_pure_tension(default_form):
    _, result = default_form
    assert int((result.forces > 0).sum()) == 1300
    assert int((result.forces < 0).sum()) == 0


def test_with_the_paper_s_soft_springs_both_tension_and_compression_appear():
    # k a / (m g) ~ 10: the soft springs of an interactive model (see the grid() docstring)
    model = build("grid-25", stiffness=100.0)
    result = solve(model)
    assert result.converged and result.stable
    f = result.forces
    assert int((f < 0).sum()) == 8 and int((f > 0).sum()) == 1292
    # the compressed springs sit at symmetric places, three squares out from the supports
    rows, cols = np.divmod(model.springs_ends[f < 0], N)
    assert sorted(set(rows.ravel().tolist())) == [3, 4, 7, 18, 21, 22]
    assert sorted(set(cols.ravel().tolist())) == [3, 4, 7, 18, 21, 22]
