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

from .._validate import BEHAVIORS, force_density_exclusive
from ..errors import ModelError
from .base import AxialMembers, _first_of
from .springs import _at, _springs

_ELASTIC = BEHAVIORS.index("elastic")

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

    @staticmethod
    def check_table(model, sl: slice, offset: int) -> None:
        """Its rows of ``model``'s spring table (within ``sl``, numbered from ``offset``):
        q finite and nonzero, no stiffness, EA or rest length, elastic, ends apart."""
        _check_rows(model, sl, offset)


def force_density_set(model, rows: np.ndarray) -> ForceDensityMembers:
    """The force-density members at ``rows`` of ``model``'s spring table."""
    law = {"force_density": _at(model.springs_force_density, rows, model)}
    return ForceDensityMembers(_springs(model, rows), rows, law)


def _check_rows(model, sl: slice, offset: int) -> None:
    """A force-density spring: q finite and nonzero, no k / EA / rest length, elastic."""
    q = model.springs_force_density[sl]
    by_q = ~np.isnan(q)
    if not by_q.any():
        return
    k, ea = model.springs_stiffness[sl], model.springs_EA[sl]
    rest = model.springs_rest_lengths[sl]
    clash = by_q & (~np.isnan(k) | ~np.isnan(ea) | (rest != 0))
    if clash.any():
        s = _first_of(clash)
        force_density_exclusive(
            s + offset,
            {
                "stiffness": None if np.isnan(k[s]) else float(k[s]),
                "EA": None if np.isnan(ea[s]) else float(ea[s]),
                "rest_length": None if rest[s] == 0 else float(rest[s]),
            },
        )
    bad = by_q & ~(np.isfinite(q) & (q != 0))
    if bad.any():
        s = _first_of(bad)
        raise ModelError(
            f"spring {s + offset}: force density must be finite and nonzero, got {q[s]}"
        )
    ends = model.springs_ends[sl]
    same = by_q & (model.positions[ends[:, 0]] == model.positions[ends[:, 1]]).all(axis=1)
    if same.any():
        s = _first_of(same)
        i, j = (int(v) for v in ends[s])
        raise ModelError(
            f"spring {s + offset}: its ends coincide (particles {i} and {j} are both at "
            f"{model.positions[i].tolist()}): a force-density member needs a length"
        )
    behavior = model.springs_behavior[sl]
    bad = by_q & (behavior != _ELASTIC)
    if bad.any():
        s = _first_of(bad)
        raise ModelError(
            f"spring {s + offset}: a force-density spring is elastic (the sign of q "
            f"makes it a tie or a strut), got behavior {BEHAVIORS[int(behavior[s])]!r}"
        )
