"""Three pinned bars meeting at one node (the paper's Fig. 4) against small-displacement theory."""

import numpy as np
import pytest

from funicular import ModelBuilder, solve


def three_bars(P, EA, theta_deg=40.0, L=1.0, cd_extra=0.0):
    theta = np.radians(theta_deg)
    m = ModelBuilder(gravity=(0, 0, 0))
    side = L / np.cos(theta)
    tops = [(-side * np.sin(theta), 0, L), (0, 0, L), (side * np.sin(theta), 0, L)]
    node = m.add_particle([0, 0, 0], mass=0.0, fixed="y")
    for q in tops:
        m.add_particle(q, mass=0.0, fixed=True)
    for b in (1, 2, 3):
        rest = None if b != 2 else L + cd_extra
        m.add_spring(b, node, EA=EA, rest_length=rest)
    m.add_load(node, [0, 0, -P])
    return m.build(), theta


@pytest.mark.parametrize("theta", [25.0, 40.0, 60.0])
def test_bar_forces_tend_to_the_linear_formula_as_load_over_EA_vanishes(theta):
    errors = []
    for ratio in (1e-2, 1e-3, 1e-4, 1e-5):
        P = 1.0
        model, t = three_bars(P, EA=P / ratio, theta_deg=theta)
        result = solve(model)
        assert result.converged
        c = np.cos(t)
        centre = P / (1 + 2 * c**3)
        side = P * c**2 / (1 + 2 * c**3)
        expected = np.array([side, centre, side])
        errors.append(np.abs(result.forces - expected).max() / P)
    errors = np.array(errors)
    # the large-displacement answer departs from the linear one in proportion to P / EA
    assert errors[-1] < 1e-4
    assert np.all(errors[1:] < errors[:-1] / 5)


def test_deflection_matches_the_linear_formula():
    P, EA, L = 1.0, 1e6, 1.0
    model, t = three_bars(P, EA, 30.0, L)
    result = solve(model)
    expected = P * L / (EA * (1 + 2 * np.cos(t) ** 3))
    assert abs(-result.positions[0, 2] - expected) / expected < 1e-4


def test_a_longer_centre_bar_puts_it_in_compression_with_no_load():
    # rest length longer than the geometry: a pure state of self-stress
    model, _ = three_bars(0.0, EA=1e4, cd_extra=1e-3)
    result = solve(model, tolerance=1e-9)
    assert result.converged
    side1, centre, side2 = result.forces
    assert centre < 0 < side1
    np.testing.assert_allclose(side1, side2, rtol=1e-9)
    # the node is in equilibrium under the bar forces alone (deformed geometry)
    x = result.positions
    units = (x[[1, 2, 3]] - x[0]) / result.lengths[:, None]
    assert np.abs(units.T @ result.forces).max() < 1e-9 * abs(centre)
