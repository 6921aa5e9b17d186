"""Solvers: static equilibrium (Newton) and time integration share one assembly."""

from .static import Equilibrium, solve, unsupported_particles

__all__ = ["Equilibrium", "solve", "unsupported_particles"]
