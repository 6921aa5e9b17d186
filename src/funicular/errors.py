"""The project's own error types.

Every problem a user can act on is raised as a :class:`FunicularError`
subclass whose message names the offending item, e.g.
``ModelError: spring 12 joins particle 3 to itself``.
"""

from __future__ import annotations

__all__ = ["FunicularError", "ModelError", "SolverError"]


class FunicularError(Exception):
    """Base class of every error funicular raises on purpose."""


class ModelError(FunicularError, ValueError):
    """The model (file, builder call or session edit) is not valid."""


class SolverError(FunicularError, RuntimeError):
    """The solver was asked something it cannot do (not: did not converge)."""
