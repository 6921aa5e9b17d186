"""Constraints: hard bounds on forces, lengths and positions of the equilibrium.

    {"kind": "force", "springs": "all", "min": 0.0}                       # tension only
    {"kind": "length", "springs": {"group": "ribs"}, "max": 1.2}
    {"kind": "position", "particles": "free", "axes": "z", "max": 0.0}

Each selected item with a finite ``min`` gives a row ``value − min ≥ 0``, with a
finite ``max`` a row ``max − value ≥ 0``. A constrained optimiser (SLSQP,
trust-constr) takes the rows and their Jacobian (one adjoint per row, from the
same factorisation); the report says, per constraint, met or violated and the worst
value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ModelError
from ..model import Model
from .goals import Quantities, zero_cotangent
from .selection import axes_of, bounds_of, check_keys, kind_of, particles_of, springs_of_selection

__all__ = ["CONSTRAINT_KINDS", "Constraint", "parse_constraint"]

CONSTRAINT_KINDS = ("force", "length", "position")


@dataclass(frozen=True)
class Constraint:
    """One constraint: ``lower ≤ value ≤ upper`` for every selected item.

    Attributes
    ----------
    number : int
    kind : str
    index : (k,) int
        Springs (force, length) or particles (position; one row per particle axis).
    axis : (k,) int
        The axis of each position item (0 otherwise).
    lower, upper : float
    """

    number: int
    kind: str
    index: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float

    @property
    def label(self) -> str:
        return f"constraint {self.number} ({self.kind})"

    def values(self, q: Quantities) -> np.ndarray:
        """The constrained values (k,)."""
        if self.kind == "force":
            return q.forces[self.index]
        if self.kind == "length":
            return q.lengths[self.index]
        return q.positions[self.index, self.axis]

    def rows(self, q: Quantities) -> np.ndarray:
        """Rows that must be ≥ 0: value − lower, then upper − value (finite sides only)."""
        v = self.values(q)
        parts = []
        if np.isfinite(self.lower):
            parts.append(v - self.lower)
        if np.isfinite(self.upper):
            parts.append(self.upper - v)
        return np.concatenate(parts)

    @property
    def n_rows(self) -> int:
        return len(self.index) * (int(np.isfinite(self.lower)) + int(np.isfinite(self.upper)))

    def cotangents(self, n: int, m: int) -> Quantities:
        """One cotangent per row (batch axis first): ±1 on the row's value."""
        k = len(self.index)
        signs = []
        if np.isfinite(self.lower):
            signs.append(1.0)
        if np.isfinite(self.upper):
            signs.append(-1.0)
        out = zero_cotangent(n, m, (k * len(signs),))
        rows = np.arange(k * len(signs))
        item = np.tile(np.arange(k), len(signs))
        sign = np.repeat(signs, k)
        if self.kind == "force":
            out.forces[rows, self.index[item]] = sign
        elif self.kind == "length":
            out.lengths[rows, self.index[item]] = sign
        else:
            out.positions[rows, self.index[item], self.axis[item]] = sign
        return out

    def report(self, q: Quantities) -> dict[str, Any]:
        """Met or violated, the worst value and by how much it misses (model units)."""
        v = self.values(q)
        below = self.lower - v if np.isfinite(self.lower) else np.full(len(v), -np.inf)
        above = v - self.upper if np.isfinite(self.upper) else np.full(len(v), -np.inf)
        miss = np.maximum(below, above)
        worst = int(np.argmax(miss))
        scale = max(
            float(np.max(np.abs(v), initial=0.0)),
            abs(self.lower) if np.isfinite(self.lower) else 0.0,
            abs(self.upper) if np.isfinite(self.upper) else 0.0,
            1e-300,
        )
        violation = max(float(miss[worst]), 0.0)
        return {
            "constraint": self.number,
            "kind": self.kind,
            "met": bool(violation <= 1e-6 * scale),
            "worst_item": int(self.index[worst]),
            "worst_value": float(v[worst]),
            "violation": violation,
            "min": None if not np.isfinite(self.lower) else self.lower,
            "max": None if not np.isfinite(self.upper) else self.upper,
        }


def parse_constraint(number: int, entry: Any, model: Model) -> Constraint:
    """One constraint entry of a goals file, checked against ``model``."""
    kind = kind_of(entry, f"constraint {number}", CONSTRAINT_KINDS)
    label = f"constraint {number} ({kind})"
    if kind == "position":
        check_keys(entry, {"kind", "particles", "axes", "min", "max"}, label)
        particles = particles_of(entry, model, label)
        axes = axes_of(entry, label)
        index, axis = np.repeat(particles, len(axes)), np.tile(axes, len(particles))
    else:
        check_keys(entry, {"kind", "springs", "group", "min", "max"}, label)
        index = springs_of_selection(entry, model, label)
        axis = np.zeros(len(index), np.int64)
        if kind == "length":
            lo, hi = bounds_of(entry, label)
            if hi < 0:
                raise ModelError(f"{label}: max must be >= 0 (a length is not negative)")
    lower, upper = bounds_of(entry, label, need_one=True)
    return Constraint(number, kind, index, axis, lower, upper)
