"""What the explicit integrators share: the stable step and the sub-steps it asks for.

Both explicit schemes are conditionally stable. The largest rate of the linearised
system is bounded by ρ (:meth:`MotionSystem.rate_bound`); a step ``dt`` larger than
``0.9 × limit / ρ`` is split into equal sub-steps, at most ``max_substeps`` of them,
beyond which :class:`~funicular.errors.SolverError` says so (use ``implicit`` then). The
bound is refreshed every step because the geometric stiffness changes as the net moves.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from typing import ClassVar

import numpy as np

from ...errors import SolverError
from ...model import Model
from .base import TimeIntegrator
from .system import MotionSystem, check_count

__all__ = ["ExplicitIntegrator", "SAFETY"]

SAFETY = 0.9
"""Fraction of the stability limit an explicit sub-step uses."""


class ExplicitIntegrator(TimeIntegrator):
    """An explicit scheme that sub-steps a step above its stable step.

    Subclasses set ``limit`` (the stable ``h ρ``) and implement :meth:`substep`.

    Parameters
    ----------
    model : Model or MotionSystem
    drag : float, optional
        Viscous drag on every free particle (None keeps a shared system's).
    max_substeps : int
        Bound on the sub-steps of one step (default 1000).
    """

    limit: ClassVar[float] = 1.0

    def __init__(
        self,
        model: Model | MotionSystem,
        *,
        drag: float | None = 0.0,
        max_substeps: int = 1000,
    ) -> None:
        self.max_substeps = check_count(max_substeps, "max_substeps")
        super().__init__(model, drag=drag)

    def stable_step(self, x: np.ndarray) -> float:
        """The largest sub-step at positions ``x`` (``inf`` when nothing moves)."""
        rho = self.system.rate_bound(x)
        return SAFETY * self.limit / rho if rho > 0 else math.inf

    def _advance(self, x: np.ndarray, v: np.ndarray, dt: float):
        rho = self.system.rate_bound(x)
        h_stable = SAFETY * self.limit / rho if rho > 0 else math.inf
        substeps = max(1, math.ceil(dt / h_stable - 1e-9)) if math.isfinite(h_stable) else 1
        if substeps > self.max_substeps:
            raise SolverError(
                f"{self.name}: the step dt = {dt:.4g} s is {dt / h_stable:.4g} times the "
                f"stable step {h_stable:.4g} s (≈ {self.limit:g}/ρ with the rate bound "
                f"ρ = {rho:.4g} 1/s from stiffness and mass), more than max_substeps = "
                f"{self.max_substeps}; use a smaller dt, softer springs or the implicit "
                "integrator"
            )
        h = dt / substeps
        for _ in range(substeps):
            x, v = self.substep(x, v, h)
            if not (np.isfinite(x).all() and np.isfinite(v).all()):
                break
        return x, v, substeps, None

    @abstractmethod
    def substep(self, x: np.ndarray, v: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
        """One sub-step of length ``h`` (within the stable step): new (x, v) arrays."""
        ...
