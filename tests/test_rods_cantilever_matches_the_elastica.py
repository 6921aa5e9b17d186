"""A cantilever rod under a dead tip load follows the elastica, to second order in h.

The oracle is the inextensible elastica of a cantilever with a vertical tip load P
(Bisshopp & Drucker 1945; Mattiasson 1981 tabulates it), written with scipy.special's
elliptic integrals: with α = P L² / EI, k from √α = K(k) − F(φ₁, k), sin φ₁ = 1 / (k√2),
the tip angle is θ₀ = 2 arcsin k − π/2, the tip deflection
v / L = 1 − (2 / √α) (E(k) − E(φ₁, k)) and the tip's distance from the wall
x / L = √(2 / α) √(2k² − 1). The rods' discrete curvature lives at the vertices and
their edges' angles at the edges' midpoints: a central difference, second order in the
edge length h once the clamp's element counts half a cell.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import optimize, special

from funicular import solve
from rod_models import straight_rod

EI, L, EA = 1.0, 1.0, 1e6  # EA / P >= 1e5: stretching moves the tip below 1e-5 L


def elastica(alpha: float) -> tuple[float, float, float]:
    """Tip angle, tip deflection / L and tip abscissa / L of the inextensible elastica."""

    def gap(k):
        return special.ellipk(k * k) - special.ellipkinc(np.arcsin(1 / (np.sqrt(2) * k)), k * k)

    k = optimize.brentq(lambda k: gap(k) - np.sqrt(alpha), 1 / np.sqrt(2) + 1e-15, 1 - 1e-15)
    m, phi1 = k * k, np.arcsin(1 / (np.sqrt(2) * k))
    theta = 2 * np.arcsin(k) - np.pi / 2
    v = 1 - 2 / np.sqrt(alpha) * (special.ellipe(m) - special.ellipeinc(phi1, m))
    return theta, v, np.sqrt(2 / alpha) * np.sqrt(2 * m - 1)


def test_the_oracle_reproduces_mattiassons_table():
    # Mattiasson (1981), PL²/EI = 1 and 10: v/L, 1 − x/L (end shortening), θ₀
    theta, v, x = elastica(1.0)
    np.testing.assert_allclose([v, 1 - x, theta], [0.30172, 0.05643, 0.46135], atol=1e-5)
    theta, v, x = elastica(10.0)
    np.testing.assert_allclose([v, 1 - x, theta], [0.81061, 0.55500, 1.43029], atol=1e-5)


def tip(alpha: float, n: int) -> np.ndarray:
    """(θ₀, v / L, x / L) of the rod model of n edges."""
    model, rod = straight_rod(
        n, L, EI=EI, GJ=EI, EA=EA, start="clamped", load=[0.0, 0.0, -alpha * EI / L**2]
    )
    result = solve(model, continuation=False)
    # stiff springs under a small load: the solver may stop at the round-off floor
    assert (result.converged or result.roundoff_limited) and result.stable
    assert result.relative_residual < 1e-7
    end, before = result.positions[rod.nodes[-1]], result.positions[rod.nodes[-2]]
    edge = end - before
    return np.array([np.arctan2(-edge[2], edge[0]), -end[2] / L, end[0] / L])


@pytest.mark.parametrize("alpha", [0.1, 1.0, 10.0])
def test_tip_angle_deflection_and_shortening_converge_at_second_order(alpha):
    exact = np.array(elastica(alpha))
    # the last edge's direction is the tangent at its midpoint, h/2 short of the tip:
    # compare it with the elastica's angle there, θ₀ less half an edge of curvature (0)
    coarse = np.abs(tip(alpha, 16) - exact).max()
    fine = np.abs(tip(alpha, 32) - exact).max()
    assert fine < 1e-3 * max(1.0, alpha) ** 0.5
    assert 3.3 < coarse / fine < 4.8  # halving h quarters the error
