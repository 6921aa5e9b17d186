"""Classical explicit Runge–Kutta (RK4), as in the Processing library the paper used."""

from __future__ import annotations

import numpy as np

from .explicit import ExplicitIntegrator

__all__ = ["RK4Integrator"]


class RK4Integrator(ExplicitIntegrator):
    """Fourth-order Runge–Kutta on (x, v); stable for ``h ρ ≤ 2.78`` (≈ 2.8 / ω_max).

    Accurate for smooth motion and nearly energy-conserving at small steps, so a model
    whose only damping acts along its springs keeps swinging (axial dampers leave the
    pendulum modes of a net undamped): give it drag or kinetic damping to settle.
    Supports move with their prescribed velocity.
    """

    name = "rk4"
    limit = 2.78

    def substep(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        free = self.system.free
        accelerations = self.system.accelerations
        fixed_v = np.where(free, 0.0, v)  # supports move with their prescribed velocity
        a1 = accelerations(x, v)
        x2, v2 = x + 0.5 * h * v, v + 0.5 * h * a1
        a2 = accelerations(x2, v2)
        x3, v3 = x + 0.5 * h * v2, v + 0.5 * h * a2
        a3 = accelerations(x3, v3)
        x4, v4 = x + h * v3, v + h * a3
        a4 = accelerations(x4, v4)
        x_new = x + (h / 6) * (v + 2 * v2 + 2 * v3 + v4)
        v_new = v + (h / 6) * (a1 + 2 * a2 + 2 * a3 + a4)
        v_new = np.where(free, v_new, fixed_v)
        return x_new, v_new
