"""Force-density members: the axial force is q·l, q the member's force density.

A member of force density q (force per unit length; q > 0 tension) between particles i
and j pulls with N = q l: a spring of zero rest length and stiffness q, whose energy
½ q l² is convex for q ≥ 0. A model of such members alone is linear (its equilibrium
solves one q-weighted Laplacian, :mod:`funicular.solvers.force_density`). The model
file's ``springs`` block holds them with a ``force_density`` in place of a stiffness
and rest length; in memory they are the rows of the spring table with a force density.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .base import AxialMembers
from .springs import _at, _springs

__all__ = ["ForceDensityMembers", "force_density_set"]


class ForceDensityMembers(AxialMembers):
    """The model's force-density members (:class:`~funicular.elements.base.AxialMembers`).

    ``linear`` is True: each member's force is linear in the positions.
    """

    kind: ClassVar[str] = "force_density"
    linear: ClassVar[bool] = True

    @property
    def convex(self) -> bool:  # type: ignore[override]
        """Convex where every force density is non-negative (½ q l² with q ≥ 0)."""
        return bool(np.all(self.springs.k >= 0))


def force_density_set(model, rows: np.ndarray) -> ForceDensityMembers:
    """The force-density members at ``rows`` of ``model``'s spring table."""
    law = {"force_density": _at(model.springs_force_density, rows, model)}
    return ForceDensityMembers(_springs(model, rows), rows, law)
