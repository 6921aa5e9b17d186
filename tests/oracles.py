"""Independent reference solutions (analytic-solutions.md), written apart from the solver."""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq


def discrete_elastic_chain(n: int, a: float, k: float, P: float, dx: float, dz: float):
    """Exact equilibrium of n springs (rest length a, stiffness k) with n-1 weights P.

    Returns node coordinates (n+1, 2) as (x, z), thrust H and V_1 (section 1 of the reference).
    """
    j = np.arange(1, n + 1)

    def shape(unknowns):
        H, V1 = unknowns
        V = V1 - P * (j - 1)
        T = np.hypot(H, V)
        lengths = a + T / k
        return lengths * H / T, -lengths * V / T

    W = P * (n - 1)
    big = 1e9 * (W + k * (abs(dx) + abs(dz)) + 1.0)

    def v1_for(H):  # z-sum is strictly decreasing in V1
        return brentq(
            lambda V1: shape([H, V1])[1].sum() - dz, -big, big, xtol=1e-300, rtol=1e-15, maxiter=500
        )

    def x_gap(H):  # x-sum is increasing in H
        return shape([H, v1_for(H)])[0].sum() - dx

    H = brentq(x_gap, 1e-12 * (W + 1.0), big, xtol=1e-300, rtol=1e-15, maxiter=500)
    V1 = v1_for(H)
    sx, sz = shape([H, V1])
    nodes = np.zeros((n + 1, 2))
    nodes[1:, 0] = np.cumsum(sx)
    nodes[1:, 1] = np.cumsum(sz)
    return nodes, H, V1


def irvine_elastic_catenary(L0: float, w: float, EA: float, span: float, s: np.ndarray):
    """Points (x, z) of Irvine's elastic catenary at unstretched arc lengths s (level supports)."""
    V = w * L0 / 2

    def x_of(H, s):
        return H * s / EA + (H / w) * (np.arcsinh(V / H) - np.arcsinh((V - w * s) / H))

    H = brentq(lambda H: x_of(H, L0) - span, 1e-9 * w * L0, 1e6 * w * L0, xtol=1e-15, rtol=1e-15)
    x = x_of(H, s)
    z = -(V * s - w * s**2 / 2) / EA - (H / w) * (
        np.sqrt(1 + (V / H) ** 2) - np.sqrt(1 + ((V - w * s) / H) ** 2)
    )
    return x, z, H


def inextensible_catenary_sag(span: float, length: float, w: float = 1.0):
    """Sag f and parameter a of the inextensible catenary with level supports."""
    a = brentq(lambda a: 2 * a * np.sinh(span / (2 * a)) - length, span / 1000, 1e6 * span)
    return a * (np.cosh(span / (2 * a)) - 1), a
