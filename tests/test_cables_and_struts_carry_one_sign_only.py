"""Tension-only springs go slack instead of pushing; compression-only ones cannot pull."""

import numpy as np

from funicular import ModelBuilder, solve
from funicular.model import TENSION_ONLY


def hanger(behavior, rest=1.5):
    b = ModelBuilder()
    top = b.add_particle([0, 0, 1], mass=0.0, fixed=True)
    mid = b.add_particle([0, 0, 0], mass=1.0)
    low = b.add_particle([0, 0, -1.0], mass=0.0, fixed=True)
    b.add_spring(top, mid, stiffness=1e3)
    b.add_spring(mid, low, stiffness=1e3, rest_length=rest, behavior=behavior)
    return b.build()


def test_a_long_cable_below_a_mass_goes_slack():
    # an elastic spring below would push the mass up; a cable of rest length 1.5 > 1 cannot
    result = solve(hanger("tension_only"))
    assert result.converged and result.stable
    assert result.forces[1] == 0.0
    assert abs(result.forces[0] - 9.81) < 1e-9
    elastic = solve(hanger("elastic"))
    assert elastic.forces[1] < 0  # the elastic spring is in compression and carries some weight


def test_a_strut_that_would_be_stretched_carries_nothing():
    result = solve(hanger("compression_only", rest=0.5))
    assert result.converged
    assert result.forces[1] == 0.0
    assert abs(result.forces[0] - 9.81) < 1e-9


def test_a_tension_only_net_in_equilibrium_has_no_compression():
    from funicular.examples import grid

    model = grid(9, inset=2, stiffness=200.0)
    model = model.replace(
        springs_behavior=np.full(model.n_springs, TENSION_ONLY),
        springs_rest_lengths=model.springs_rest_lengths * 1.05,
    )
    result = solve(model)
    assert result.converged
    assert result.forces.min() >= 0.0
    assert np.abs(result.residuals).max() <= 1e-9 * 9.81 * 81
