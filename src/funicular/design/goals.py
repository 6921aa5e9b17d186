"""Goals: what the designer asks of the equilibrium, as one loss.

    loss = Σ_goals weight × mean over the goal's items of (error)²

=============  ========================  ===============================================
kind           items                     error of an item
=============  ========================  ===============================================
position       particles (and axes)      distance to the target (along the named axes)
force          springs                   axial force − target (+ tension)
length         springs                   length − target
equal_force    springs                   force − the mean force of the selection
equal_length   springs                   length − the mean length of the selection
reaction       supports (and axes)       size of reaction − target (along the axes)
load_path      springs (default all)     the goal is Σ |N|·l itself (weight × load path)
=============  ========================  ===============================================

A goal sees only the equilibrium's quantities (:class:`Quantities`: positions,
forces, lengths, reactions), never a solver; its derivative with respect to them
(a cotangent of the same shape) is what the adjoint pulls back onto the parameters.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from .._validate import is_number
from ..errors import ModelError
from ..model import Model
from .selection import (
    axes_of,
    check_keys,
    kind_of,
    particles_of,
    springs_of_selection,
    target_of,
)

__all__ = ["GOAL_KINDS", "Goal", "Quantities", "parse_goal", "zero_cotangent"]

GOAL_KINDS = ("position", "force", "length", "equal_force", "equal_length", "reaction", "load_path")


class Quantities(NamedTuple):
    """Equilibrium quantities a goal reads — or, as a cotangent, its derivative by them.

    Attributes
    ----------
    positions : (..., n, 3)
    forces : (..., m)
    lengths : (..., m)
    reactions : (..., n, 3)
    """

    positions: np.ndarray
    forces: np.ndarray
    lengths: np.ndarray
    reactions: np.ndarray


def zero_cotangent(n: int, m: int, batch: tuple[int, ...] = ()) -> Quantities:
    """A zero cotangent for n particles and m springs, with a leading ``batch`` shape."""
    return Quantities(
        np.zeros(batch + (n, 3)), np.zeros(batch + (m,)), np.zeros(batch + (m,)),
        np.zeros(batch + (n, 3)),
    )  # fmt: skip


@dataclass(frozen=True)
class Goal:
    """One goal.

    Attributes
    ----------
    number : int
        Its position in the goals file (for messages and reports).
    kind : str
    weight : float
    index : (k,) int
        Particles (position, reaction) or springs (the others).
    axes : (a,) int
        Axes of position and reaction goals.
    target : (k, a) float
        Targets (force and length goals: a = 1; equal_force, equal_length, load_path: empty).
    """

    number: int
    kind: str
    weight: float
    index: np.ndarray
    axes: np.ndarray
    target: np.ndarray

    @property
    def label(self) -> str:
        return f"goal {self.number} ({self.kind})"

    def errors(self, q: Quantities) -> np.ndarray:
        """Per item error (k,): signed for force, length and the equal kinds, sizes otherwise."""
        e = self._offsets(q)
        if self.kind in ("position", "reaction"):
            return np.sqrt(np.einsum("ka,ka->k", e, e))
        return e

    def loss(self, q: Quantities) -> float:
        """This goal's term of the loss."""
        if self.kind == "load_path":
            return self.weight * float(np.sum(np.abs(q.forces[self.index]) * q.lengths[self.index]))
        e = self._offsets(q)
        return self.weight * float(np.sum(e * e)) / len(self.index)

    def add_cotangent(self, q: Quantities, out: Quantities, scale: float = 1.0) -> None:
        """Add scale × ∂(this goal's loss)/∂(quantities) to ``out``."""
        w = scale * self.weight
        i = self.index
        if self.kind == "load_path":
            out.forces[i] += w * np.sign(q.forces[i]) * q.lengths[i]
            out.lengths[i] += w * np.abs(q.forces[i])
            return
        e = self._offsets(q) * (2.0 * w / len(i))
        if self.kind == "position":
            out.positions[i[:, None], self.axes[None, :]] += e
        elif self.kind == "reaction":
            out.reactions[i[:, None], self.axes[None, :]] += e
        elif self.kind in ("length", "equal_length"):  # equal: Σ offsets = 0, the mean drops out
            out.lengths[i] += e
        else:  # force, equal_force (Σ offsets = 0, so the mean's derivative drops out)
            out.forces[i] += e

    # ------------------------------------------------- as least-squares residuals
    @property
    def is_least_squares(self) -> bool:
        """Whether the term is a sum of squares (every kind but load_path)."""
        return self.kind != "load_path"

    @property
    def n_residuals(self) -> int:
        """Length of :meth:`residuals`: one per item and axis."""
        if self.kind in ("position", "reaction"):
            return len(self.index) * len(self.axes)
        return len(self.index)

    def residuals(self, q: Quantities) -> np.ndarray:
        """(r,) residuals whose squares sum to this goal's term: √(weight / items) × offset."""
        return self._root() * self._offsets(q).ravel()

    def residual_tangent(self, dq: Quantities) -> np.ndarray:
        """(r,) change of :meth:`residuals` for a change ``dq`` of the quantities."""
        return self._root() * self._offsets(dq, linear=True).ravel()

    def add_residual_cotangent(self, u: np.ndarray, out: Quantities) -> None:
        """Add (∂ residuals / ∂ quantities)ᵀ u to ``out`` (u of shape (..., r))."""
        i = self.index
        lead = u.shape[:-1]
        c = self._root() * u
        if self.kind in ("position", "reaction"):
            c = c.reshape(lead + (len(i), len(self.axes)))
            target = out.positions if self.kind == "position" else out.reactions
            target[..., i[:, None], self.axes[None, :]] += c
            return
        if self.kind in ("equal_force", "equal_length"):
            c = c - c.mean(axis=-1, keepdims=True)  # the mean is subtracted from every item
        if self.kind in ("length", "equal_length"):
            out.lengths[..., i] += c
        else:
            out.forces[..., i] += c

    def _root(self) -> float:
        if self.kind == "load_path":
            raise ModelError(f"{self.label}: a load path is not a sum of squares")
        return float(np.sqrt(self.weight / len(self.index)))

    def worst(self, q: Quantities) -> float:
        """The largest item error in model units (the load path itself for load_path)."""
        if self.kind == "load_path":
            return float(np.sum(np.abs(q.forces[self.index]) * q.lengths[self.index]))
        return float(np.max(np.abs(self.errors(q)), initial=0.0))

    def _offsets(self, q: Quantities, linear: bool = False) -> np.ndarray:
        """Offsets from the targets (``linear``: without the targets, for a change of q)."""
        i = self.index
        target = 0.0 if linear else self.target
        if self.kind == "position":
            return q.positions[i[:, None], self.axes[None, :]] - target
        if self.kind == "reaction":
            return q.reactions[i[:, None], self.axes[None, :]] - target
        if self.kind == "force":
            return q.forces[i] - (0.0 if linear else self.target[:, 0])
        if self.kind == "length":
            return q.lengths[i] - (0.0 if linear else self.target[:, 0])
        if self.kind == "equal_length":
            lengths = q.lengths[i]
            return lengths - lengths.mean()
        f = q.forces[i]  # equal_force
        return f - f.mean()


def parse_goal(number: int, entry: Any, model: Model, targets: Any = None) -> Goal:
    """One goal entry of a goals file, checked against ``model``.

    ``targets`` resolves a target given as a file name (the goals file's folder);
    None refuses such targets.
    """
    kind = kind_of(entry, f"goal {number}", GOAL_KINDS)
    label = f"goal {number} ({kind})"
    weight = entry.get("weight", 1.0)
    if isinstance(weight, bool) or not is_number(weight) or not (0 <= weight < float("inf")):
        raise ModelError(f"{label}: 'weight' must be a finite number >= 0, got {weight!r}")
    common = {"kind", "weight"}
    empty = np.zeros((0, 0))
    none = np.zeros(0, np.int64)
    if kind in ("position", "reaction"):
        check_keys(entry, common | {"particles", "axes", "target"}, label)
        default = "free" if kind == "position" else None
        if kind == "reaction" and "particles" not in entry:
            particles = np.flatnonzero(model.fixed.any(axis=1))
            if not len(particles):
                raise ModelError(f"{label}: the model has no supports")
        else:
            particles = particles_of(entry, model, label, default)
        axes = axes_of(entry, label)
        if kind == "reaction":
            held = model.fixed[particles[:, None], axes[None, :]]
            if not held.all():
                p, a = np.argwhere(~held)[0]
                raise ModelError(
                    f"{label}: particle {int(particles[p])} is not restrained along "
                    f"{'xyz'[int(axes[a])]}, so it has no reaction there"
                )
        target = _target(entry, (len(particles), len(axes)), label, targets, default=None)
        return Goal(number, kind, float(weight), particles, axes, target)
    if kind in ("force", "length"):
        check_keys(entry, common | {"springs", "group", "target"}, label)
        springs = springs_of_selection(entry, model, label)
        target = _target(entry, (len(springs), 1), label, targets, default=None)
        if kind == "length" and np.any(target < 0):
            raise ModelError(f"{label}: a target length must be >= 0")
        return Goal(number, kind, float(weight), springs, none, target)
    check_keys(entry, common | {"springs", "group"}, label)
    springs = springs_of_selection(entry, model, label)
    if kind == "equal_force" and len(springs) < 2:
        raise ModelError(f"{label}: equal forces need two or more springs")
    if kind == "equal_length" and len(springs) < 2:
        raise ModelError(f"{label}: equal lengths need two or more springs")
    return Goal(number, kind, float(weight), springs, none, empty)


def _target(entry: dict, shape: tuple[int, int], label: str, targets: Any, default: Any):
    if "target" not in entry:
        raise ModelError(f"{label}: missing 'target'")
    value = entry["target"]
    if isinstance(value, str):
        if targets is None:
            raise ModelError(
                f"{label}: target {value!r} names a file, which only a goals file read from "
                "disk can do"
            )
        value = targets(value, label)
    return target_of(value, shape, label)
