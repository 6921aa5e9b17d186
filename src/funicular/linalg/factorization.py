"""What every back end returns: a factorised matrix, or the news that it is not definite."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import SolverError

__all__ = ["Factorization"]


class Factorization:
    """A factorised matrix: ``solve(b)`` and whether the matrix was positive definite.

    ``positive_definite`` is False when the factorisation met a non-positive
    pivot; ``solve`` is then unavailable. ``negative_pivots`` counts them where
    the back end can tell (its inertia, by Sylvester's law), else 0.
    """

    def __init__(self, solve: Any, positive_definite: bool, negative_pivots: int = 0) -> None:
        self._solve = solve
        self.positive_definite = positive_definite
        self.negative_pivots = negative_pivots

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve A x = b."""
        if self._solve is None:
            raise SolverError("the matrix is not positive definite; it has no factorisation to use")
        return self._solve(b)
