"""Symplectic (semi-implicit) Euler: the cheap explicit scheme."""

from __future__ import annotations

import numpy as np

from .explicit import ExplicitIntegrator

__all__ = ["SemiImplicitEulerIntegrator"]


class SemiImplicitEulerIntegrator(ExplicitIntegrator):
    """``v' = v + h a(x, v)``, ``x' = x + h v'``: energy oscillates but does not drift.

    Linearly stable up to ``h ω = 2``, but near that limit the nonlinear coupling of a
    swinging net pumps energy into the stiff modes, so a sub-step keeps ``h ρ ≤ 1.4``
    (warp.sim calls this scheme ``SemiImplicitIntegrator``).
    """

    name = "semi-implicit"
    limit = 1.4

    def substep(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        v_new = v + h * self.system.accelerations(x, v)
        return x + h * v_new, v_new
