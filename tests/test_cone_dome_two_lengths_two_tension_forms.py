"""cone-dome (paper, Fig. 5): one net, two sets of lengths, two pure-tension forms."""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from funicular.errors import ModelError
from funicular.examples import build

RADIUS, RINGS, RADIALS = 5.0, 8, 16


def _meridians(positions):
    """(radials, rings + 1, 3): crown, ring 1 ... support ring along each meridian."""
    rings = positions[1:].reshape(RINGS, RADIALS, 3).transpose(1, 0, 2)
    crown = np.broadcast_to(positions[0], (RADIALS, 1, 3))
    return np.concatenate([crown, rings], axis=1)


@pytest.fixture(scope="module")
def forms():
    out = {}
    for shape in ("cone", "dome"):
        model = build("cone-dome", shape=shape)
        out[shape] = (model, solve(model))
    return out


def test_same_net_and_weights_only_the_lengths_differ(forms):
    cone, dome = forms["cone"][0], forms["dome"][0]
    assert np.array_equal(cone.springs_ends, dome.springs_ends)
    assert np.array_equal(cone.masses, dome.masses)
    assert np.array_equal(cone.positions, dome.positions)  # both drawn flat
    assert not np.allclose(cone.springs_rest_lengths, dome.springs_rest_lengths)


def test_both_hang_in_pure_tension(forms):
    for shape, (_, result) in forms.items():
        assert result.converged and result.stable, shape
        assert np.all(result.forces > 0), shape


def test_the_cone_has_straight_meridians(forms):
    _, result = forms["cone"]
    worst = 0.0
    for line in _meridians(result.positions):
        r = np.linalg.norm(line[:, :2], axis=1)
        slope, offset = np.polyfit(r, line[:, 2], 1)
        worst = max(worst, float(np.abs(line[:, 2] - (slope * r + offset)).max()))
    assert worst < 1e-6 * RADIUS
    # and it is a cone, not a flat disc: the crown hangs 1.5 below the supports
    assert result.positions[0, 2] == pytest.approx(-1.5, abs=1e-6)


def _sphere_fit(points):
    """Least-squares sphere |p - c|^2 = R^2, linear in (c, R^2 - |c|^2)."""
    A = np.column_stack([2 * points, np.ones(len(points))])
    b = (points**2).sum(axis=1)
    sol, *_ = np.linalg.lstsq(A, b, rcond=None)
    centre = sol[:3]
    return centre, float(np.sqrt(sol[3] + centre @ centre))


def test_the_dome_is_a_sphere_and_the_cone_is_not(forms):
    deviations = {}
    for shape, (_, result) in forms.items():
        centre, radius = _sphere_fit(result.positions)
        gap = np.abs(np.linalg.norm(result.positions - centre, axis=1) - radius)
        deviations[shape] = float(gap.max() / radius)
    assert deviations["dome"] < 1e-7
    assert deviations["cone"] > 1e-3


def test_a_dome_too_steep_for_tension_hoops_is_refused():
    with pytest.raises(ModelError, match="would need compression in hoop 7; choose a smaller rise"):
        build("cone-dome", rise=3.0)
