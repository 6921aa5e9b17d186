"""Rod columns lose stability at Euler's loads; a rod clamped end to end rolls into a circle.

Euler's critical loads P_cr = π² EI / (K L)², with K = 1 pinned–pinned (fork supports:
the ends turn freely, their twist held), K = 1/2 fixed–fixed and K = 2 for a cantilever.
The straight compressed column is an equilibrium at every load; the lowest eigenvalue of
the exact Hessian there (:func:`buckling_mode`) is positive below P_cr and negative above
it, its eigenvector the Euler mode, sin(π s / L), 1 − cos(2π s / L), 1 − cos(π s / 2L).
The discrete critical load is within (π / n)² / 12 of Euler's, so ±3 % brackets it at
n = 16. The section is a strip (EI2 = 3 EI1): the column buckles about its weak axis m1,
across it (in y).

A rod of length L whose two ends are clamped at one point with one tangent bends into
a circle of radius L / 2π under the end moment M = 2π EI / L (the least bending energy
of a closed curve, ∫ κ² ≥ (2π)² / L by Cauchy–Schwarz).
"""

from __future__ import annotations

import numpy as np
import pytest

from funicular import solve
from funicular.elements.rods import buckling_mode, place_rod
from rod_models import straight_rod

EI, L, EA, N = 1.0, 1.0, 1e5, 16

COLUMNS = {  # ends, K² (P_cr = π² EI / K² L²), the Euler mode of s / L
    "pinned-pinned": (("fork", "fork"), 1.0, lambda s: np.sin(np.pi * s)),
    "fixed-fixed": (("clamped", "clamped"), 0.25, lambda s: 1 - np.cos(2 * np.pi * s)),
    "cantilever": (("clamped", "free"), 4.0, lambda s: 1 - np.cos(np.pi * s / 2)),
}


def column(name: str, load: float):
    """The column model under an end thrust ``load`` and its rod, drawn straight at its
    compressed length (an equilibrium)."""
    (start, end), _, _ = COLUMNS[name]
    model, rod = straight_rod(
        N,
        L,
        EI=EI,
        EI2=3 * EI,
        GJ=EI,
        EA=EA,
        start=start,
        end=end,
        load=[-load, 0.0, 0.0],
        slide=end != "free",
    )
    s = np.linspace(0.0, L * (1 - load / EA), N + 1)
    return place_rod(model, rod, np.c_[s, 0 * s, 0 * s]), rod


@pytest.mark.parametrize("name", list(COLUMNS))
def test_the_stability_verdict_flips_at_eulers_load_with_the_euler_mode(name):
    _, k2, shape = COLUMNS[name]
    critical = np.pi**2 * EI / (k2 * L**2)
    model, rod = column(name, 0.97 * critical)
    lowest, _ = buckling_mode(model, model.positions)
    assert lowest > 0
    result = solve(model, check_stability=True, max_iterations=1)
    assert result.converged and result.stable  # the straight form, verified stable
    model, rod = column(name, 1.03 * critical)
    lowest, mode = buckling_mode(model, model.positions)
    assert lowest < 0
    lateral = mode[rod.nodes]
    lateral = lateral / lateral[np.argmax(np.abs(lateral[:, 1])), 1]
    s = np.linspace(0.0, 1.0, N + 1)
    expected = shape(s) / shape(s).max()
    np.testing.assert_allclose(lateral[:, 1], expected, rtol=0, atol=0.02)
    np.testing.assert_allclose(lateral[:, [0, 2]], 0.0, atol=1e-6)


def test_past_eulers_load_the_solver_leaves_the_straight_saddle_for_a_bent_minimum():
    critical = np.pi**2 * EI / L**2
    model, rod = column("pinned-pinned", 1.03 * critical)
    result = solve(model)
    assert result.converged and result.stable
    # a 3 % overload bends it by about (8 · 0.03)^½ rad at the ends: far off straight
    assert np.abs(result.positions[rod.nodes, 1]).max() > 0.05 * L
    assert np.abs(result.positions[rod.nodes, 2]).max() < 1e-8  # across the weak axis


@pytest.mark.parametrize("n", [16, 32])
def test_a_rod_clamped_end_to_end_rolls_into_a_circle_under_two_pi_ei_over_l(n):
    model, rod = straight_rod(
        n,
        L,
        EI=EI,
        EI2=3 * EI,
        GJ=EI,
        EA=EA,
        start="clamped",
        end="clamped",
        normal=[0.0, 1.0, 0.0],
    )
    radius = L / (2 * np.pi)
    phi = np.linspace(0.0, 2 * np.pi, n + 1)
    start = np.c_[1.05 * radius * np.sin(phi), 0 * phi, radius * (1 - np.cos(phi))]
    model = place_rod(model, rod, start, tangents=([1.0, 0, 0], [1.0, 0, 0]))
    result = solve(model)
    assert result.converged and result.stable
    x = result.positions[rod.nodes]
    bound = (np.pi / n) ** 2  # the polygon's chords against the arc
    centre = np.array([0.0, 0.0, radius])
    np.testing.assert_allclose(np.linalg.norm(x - centre, axis=1), radius, rtol=bound / 2)
    moments = rod.moments(result.positions)
    np.testing.assert_allclose(-moments[:, 0], 2 * np.pi * EI / L, rtol=bound)
    np.testing.assert_allclose(moments[:, 1:], 0.0, atol=1e-6 * EI / L)
