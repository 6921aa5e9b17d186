"""The discrete elastic chain: the particle-spring answer is exact, so it must match it."""

import numpy as np
import pytest

from funicular import solve
from funicular.examples import chain
from oracles import discrete_elastic_chain, irvine_elastic_catenary

G = 9.81


@pytest.mark.parametrize("n", [2, 7, 40])
@pytest.mark.parametrize("k", [50.0, 1e3, 1e6])
@pytest.mark.parametrize("rise", [0.0, 2.5, -4.0])
def test_chain_matches_discrete_exact_solution(n, k, rise):
    span, a, mass = 10.0, 1.3 * 10.0 / n, 1.5
    model = chain(n, rest_length=a, span=span, rise=rise, mass=mass, stiffness=k)
    result = solve(model, tolerance=1e-14)
    assert result.converged or result.roundoff_limited, result.reason
    nodes, H, _ = discrete_elastic_chain(n, a, k, mass * G, span, rise)
    error = np.abs(result.positions[:, [0, 2]] - nodes).max() / span
    assert error < 1e-10
    # every spring carries the same horizontal thrust H
    d = np.diff(result.positions, axis=0)
    horizontal = result.forces * d[:, 0] / result.lengths
    # forces k (l - L) inherit the round-off of the lengths, k·eps·span
    roundoff = 100 * np.finfo(float).eps * k * span / H
    np.testing.assert_allclose(horizontal, H, rtol=max(1e-9, roundoff))
    assert result.stable


def test_chain_stays_in_its_plane():
    result = solve(chain(12, rest_length=1.0, span=10.0, stiffness=1e4))
    assert np.abs(result.positions[:, 1]).max() == 0.0


@pytest.mark.parametrize("EA", [2e3, 2e4])
def test_chain_converges_to_irvine_elastic_catenary_at_second_order(EA):
    L0, span, w = 12.0, 10.0, 1.0  # unstretched length, span, weight per unstretched length
    errors = []
    sizes = [8, 16, 32, 64]
    for n in sizes:
        a = L0 / n
        model = chain(n, rest_length=a, span=span, mass=w * a / G, stiffness=EA / a)
        result = solve(model)
        assert result.converged
        s = np.arange(n + 1) * a
        x, z, _ = irvine_elastic_catenary(L0, w, EA, span, s)
        errors.append(np.abs(result.positions[:, 2] - z).max() / span)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.9), orders
    assert errors[-1] < 1e-4
