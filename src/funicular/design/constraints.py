"""Constraints: hard bounds on forces, lengths and positions of the equilibrium.

One class per kind, :class:`ForceConstraint`, :class:`LengthConstraint` and
:class:`PositionConstraint`; in a goals file::

    {"kind": "force", "springs": "all", "min": 0.0}                       # tension only
    {"kind": "length", "springs": {"group": "ribs"}, "max": 1.2}
    {"kind": "position", "particles": "free", "axes": "z", "max": 0.0}

and in Python ``ForceConstraint(springs="all", min=0.0)``.

Each selected item with a finite ``min`` gives a row ``value − min ≥ 0``, with a
finite ``max`` a row ``max − value ≥ 0``. A constrained optimiser (SLSQP,
trust-constr) takes the rows and their Jacobian (one adjoint per row, from the
same factorisation); the report says, per constraint, met or violated and the worst
value.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from ..errors import ModelError
from ..model import Model
from .goals import Quantities, zero_cotangent
from .selection import (
    BoundedItem,
    Slots,
    axes_of,
    bounds_of,
    check_keys,
    particles_of,
    springs_of_selection,
)

__all__ = [
    "CONSTRAINT_KINDS",
    "CONSTRAINT_TYPES",
    "Constraint",
    "ForceConstraint",
    "LengthConstraint",
    "PositionConstraint",
]


@dataclass(frozen=True, kw_only=True, eq=False)
class Constraint(BoundedItem, ABC):
    """One constraint: ``min ≤ value ≤ max`` for every selected item.

    A subclass sets :attr:`kind` and implements the selection (:meth:`_select`),
    :meth:`values` and :meth:`_mark` (where a row's ±1 goes in a cotangent).

    Attributes
    ----------
    min, max : float, optional
        At least one of them.
    """

    family: ClassVar[str] = "constraint"

    @classmethod
    def from_entry(cls, number: int, entry: dict, model: Model) -> Constraint:
        """A bound constraint of this class from a goals-file ``entry`` (its kind read)."""
        label = f"constraint {number} ({cls.kind})"
        check_keys(entry, {"kind", "min", "max"} | set(cls.keys), label)
        constraint = cls.spec(entry)
        index, axis = constraint._select(entry, model, label)
        lower, upper = bounds_of(entry, label, need_one=True)
        object.__setattr__(constraint, "_bound", Slots(number, index, axis, lower, upper))
        return constraint

    @abstractmethod
    def _select(self, entry: dict, model: Model, label: str) -> tuple[np.ndarray, np.ndarray]:
        """(index, axis) of the items ``entry`` selects on ``model``."""

    @abstractmethod
    def values(self, q: Quantities) -> np.ndarray:
        """The constrained values (k,)."""

    @abstractmethod
    def _mark(self, out: Quantities, rows: np.ndarray, item: np.ndarray, sign: np.ndarray):
        """Put ``sign`` at each row's item in the batched cotangent ``out``."""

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
        self._mark(out, rows, item, np.repeat(signs, k))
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


@dataclass(frozen=True, kw_only=True, eq=False)
class _SpringConstraint(Constraint):
    keys: ClassVar[frozenset[str]] = frozenset({"springs", "group"})
    _field: ClassVar[str] = "forces"
    springs: Any = None
    group: Any = None

    def _select(self, entry, model, label):
        index = springs_of_selection(entry, model, label)
        return index, np.zeros(len(index), np.int64)

    def values(self, q):
        return getattr(q, self._field)[self.index]

    def _mark(self, out, rows, item, sign):
        getattr(out, self._field)[rows, self.index[item]] = sign


@dataclass(frozen=True, kw_only=True, eq=False)
class ForceConstraint(_SpringConstraint):
    """Bounds on the axial forces of springs (``min=0.0``: tension only).

    Parameters
    ----------
    springs : selection, optional
        Indices, ``"all"`` (default) or ``{"group": NAME}``.
    group : str, optional
        Short for ``springs={"group": NAME}``.
    min, max : float, optional
    """

    kind: ClassVar[str] = "force"


@dataclass(frozen=True, kw_only=True, eq=False)
class LengthConstraint(_SpringConstraint):
    """Bounds on the lengths of springs; arguments as :class:`ForceConstraint`."""

    kind: ClassVar[str] = "length"
    _field: ClassVar[str] = "lengths"

    def _select(self, entry, model, label):
        out = super()._select(entry, model, label)
        lo, hi = bounds_of(entry, label)
        if hi < 0:
            raise ModelError(f"{label}: max must be >= 0 (a length is not negative)")
        return out


@dataclass(frozen=True, kw_only=True, eq=False)
class PositionConstraint(Constraint):
    """Bounds on coordinates of particles along axes.

    Parameters
    ----------
    particles : selection, optional
        Default ``"free"``.
    axes : str, optional
        Default ``"xyz"``.
    min, max : float, optional
    """

    kind: ClassVar[str] = "position"
    keys: ClassVar[frozenset[str]] = frozenset({"particles", "axes"})
    particles: Any = None
    axes: Any = None

    def _select(self, entry, model, label):
        particles = particles_of(entry, model, label)
        axes = axes_of(entry, label)
        return np.repeat(particles, len(axes)), np.tile(axes, len(particles))

    def values(self, q):
        return q.positions[self.index, self.axis]

    def _mark(self, out, rows, item, sign):
        out.positions[rows, self.index[item], self.axis[item]] = sign


#: The constraint classes a goals file names, in the order its messages list them.
CONSTRAINT_TYPES: tuple[type[Constraint], ...] = (
    ForceConstraint, LengthConstraint, PositionConstraint,
)  # fmt: skip
CONSTRAINT_KINDS = tuple(t.kind for t in CONSTRAINT_TYPES)
