"""Goals: what the designer asks of the equilibrium, as one loss.

    loss = Σ_goals weight × mean over the goal's items of (error / scale)²

Each kind's ``scale`` is a size of the model in the error's unit, so that every
term is dimensionless and a weight means relative importance whatever the units:

* positions, heights and lengths: the model's **span** (:func:`span`), the largest
  extent of the supports' bounding box (of all particles' when fewer than two
  particles are restrained);
* forces, equal forces and reactions: the **mean member force** (:func:`force_scale`),
  the mean |N| of the springs in the equilibrium of the model as drawn (the
  optimisation's start);
* the load path Σ |N|·l: the mean member force × the span.

==============  ============  =====================  ========================================
class           file kind     items                  error of an item
==============  ============  =====================  ========================================
TargetPosition  position      particles (and axes)   distance to the target (along the axes)
TargetHeight    position      particles (axis z)     z − the target height
TargetForce     force         springs                axial force − target (+ tension)
TargetLength    length        springs                length − target
EqualForce      equal_force   springs                force − the mean force of the selection
EqualLength     equal_length  springs                length − the mean length of the selection
TargetReaction  reaction      supports (and axes)    size of reaction − target (along the axes)
LoadPath        load_path     springs (default all)  the goal is Σ |N|·l itself (weight × it)
==============  ============  =====================  ========================================

A goal is built with keyword arguments, selections as the goals file writes them
(a list of indices, ``"all"``, ``"free"``, ``{"group": NAME}``), and checked
against a model when it is *bound* (:meth:`Goal.bind`, which
:func:`funicular.design.optimize` does): binding resolves the selection and the
target into index and target arrays, and every problem is a
:class:`~funicular.errors.ModelError` naming the goal. A bound goal sees only the
equilibrium's quantities (:class:`Quantities`: positions, forces, lengths,
reactions), never a solver; its derivative with respect to them (a cotangent of
the same shape) is what the adjoint pulls back onto the parameters.

>>> import funicular
>>> model = funicular.examples.build("cable-net", n=5)
>>> goal = TargetForce(group="boundary", target=20.0).bind(model)
>>> goal.label, goal.index.shape, goal.target.shape
('goal 1 (force)', (16,), (16, 1))
"""

from __future__ import annotations

import copy
import hashlib
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .._validate import is_number
from ..errors import ModelError, SolverError
from ..model import Model
from .selection import (
    Item,
    axes_of,
    check_keys,
    entry_value,
    particles_of,
    springs_of_selection,
    target_of,
)

__all__ = [
    "GOAL_KINDS",
    "GOAL_TYPES",
    "EqualForce",
    "EqualLength",
    "Goal",
    "LoadPath",
    "Quantities",
    "TargetForce",
    "TargetHeight",
    "TargetLength",
    "TargetPosition",
    "TargetReaction",
    "entry_value",
    "force_scale",
    "span",
    "weight_of",
    "zero_cotangent",
]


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


class _Bound(NamedTuple):
    number: int
    index: np.ndarray
    axis_index: np.ndarray
    unit: float | None  # None until first asked: then the scale of ``model``
    model: Any = None


def weight_of(entry: dict, label: str) -> float:
    """The ``weight`` of a goal entry (default 1): a finite number >= 0."""
    weight = entry.get("weight", 1.0)
    if isinstance(weight, bool) or not is_number(weight) or not (0 <= weight < math.inf):
        raise ModelError(f"{label}: 'weight' must be a finite number >= 0, got {weight!r}")
    return float(weight)


@dataclass(frozen=True, kw_only=True, eq=False)
class Goal(Item, ABC):
    """One goal: a term of the loss, its residuals and their derivatives.

    A subclass sets :attr:`kind` (the goals file's name for it) and :attr:`keys`
    (the entry keys it takes besides ``kind`` and ``weight``: its fields of the
    same names) and implements :meth:`_resolve` (selection and target against a
    model), :meth:`_offsets` (each item's offset from its target) and :meth:`_add`
    (where a cotangent goes).

    Attributes
    ----------
    weight : float
        The goal's weight in the loss (>= 0).
    """

    family: ClassVar[str] = "goal"
    #: Whether the goal measures an error in model units (the load path does not).
    measures_error: ClassVar[bool] = True
    #: Whether the term is a sum of squares (every kind but the load path).
    is_least_squares: ClassVar[bool] = True
    #: What :meth:`scale` is, in words (reports say "0.3 % of the span").
    scale_name: ClassVar[str] = "span"
    weight: float = 1.0

    # ---------------------------------------------------------- building
    def entry(self) -> dict[str, Any]:
        """This goal as a ``funicular-goals`` entry (fields left at None are left out)."""
        out = self._given()
        if self.weight != 1.0:
            out["weight"] = entry_value(self.weight)
        return out

    def bind(self, model: Model, number: int = 1, targets: Any = None) -> Goal:
        """This goal checked against ``model``: a copy holding its index and target arrays.

        ``number`` is its place in the goal list, from 1 (messages say ``goal NUMBER (kind)``);
        ``targets`` resolves a target given as a file name (None refuses such targets).
        """
        return type(self).from_entry(number, self.entry(), model, targets)

    @classmethod
    def from_entry(cls, number: int, entry: dict, model: Model, targets: Any = None) -> Goal:
        """A bound goal of this class from a goals-file ``entry`` (its kind already read)."""
        label = f"goal {number} ({cls.kind})"
        weight = weight_of(entry, label)
        check_keys(entry, {"kind", "weight"} | set(cls.keys), label)
        goal = cls.spec({**entry, "weight": weight})
        index, axes, target = goal._resolve(entry, model, label, targets)
        if target is not None:
            object.__setattr__(goal, "target", target)
        object.__setattr__(goal, "_bound", _Bound(number, index, axes, None, model))
        return goal

    def with_unit(self, unit: float) -> Goal:
        """This bound goal with the scale ``unit`` in place of its model's.

        An optimisation that goes on from an earlier one keeps the earlier scales, so
        that its losses are the same numbers.
        """
        unit = float(unit)
        if not (unit > 0 and math.isfinite(unit)):
            raise ModelError(f"{self.label}: a scale must be a finite number > 0, got {unit!r}")
        goal = copy.copy(self)
        object.__setattr__(goal, "_bound", self._need()._replace(unit=unit, model=None))
        return goal

    @classmethod
    def spec(cls, entry: dict) -> Goal:
        """The unbound goal of a goals-file ``entry``, its values as they stand (unchecked)."""
        if "target" in {f.name for f in fields(cls)} and "target" not in entry:
            entry = {**entry, "target": None}  # required: binding refuses the entry without it
        return super().spec(entry)

    @abstractmethod
    def _resolve(
        self, entry: dict, model: Model, label: str, targets: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """(index, axis index, target or None) of ``entry`` on ``model``."""

    def scale(self, model: Model) -> float:
        """The goal's unit on ``model``: its errors enter the loss divided by it.

        The span (:func:`span`) for the kinds that measure lengths and positions;
        the force kinds and the load path override it.
        """
        return span(model)

    # ------------------------------------------------------------ bound
    @property
    def axis_index(self) -> np.ndarray:
        """(a,) int: the axes of position and reaction goals (empty for the others)."""
        return self._need().axis_index

    @property
    def unit(self) -> float:
        """:meth:`scale` of the model it was bound to (computed when first asked)."""
        bound = self._need()
        if bound.unit is None:
            unit = float(self.scale(bound.model))
            object.__setattr__(self, "_bound", bound._replace(unit=unit, model=None))
            return unit
        return bound.unit

    # ------------------------------------------------------------- values
    def _offsets(self, q: Quantities, linear: bool = False) -> np.ndarray:
        """Offsets from the targets in model units (``linear``: without them, for a change).

        A kind whose loss is not a sum of squared offsets (the load path) overrides
        :meth:`errors`, :meth:`loss` and :meth:`add_cotangent` instead and has none."""
        raise TypeError(f"{type(self).__name__} has no offsets: it defines its loss itself")

    def _add(self, c: np.ndarray, out: Quantities) -> None:
        """Add ``c`` (shaped like the offsets) where the goal reads, in ``out`` (a kind
        without offsets has nothing to add: see :meth:`_offsets`)."""
        raise TypeError(f"{type(self).__name__} has no offsets: it defines its loss itself")

    def errors(self, q: Quantities) -> np.ndarray:
        """Per item error (k,) in model units: signed, sizes for coordinate goals."""
        return self._offsets(q)

    def loss(self, q: Quantities) -> float:
        """This goal's term of the loss."""
        e = self._offsets(q) / self.unit
        return self.weight * float(np.sum(e * e)) / len(self.index)

    def worst(self, q: Quantities) -> float:
        """The largest item error in model units."""
        return float(np.max(np.abs(self.errors(q)), initial=0.0))

    def add_cotangent(self, q: Quantities, out: Quantities, factor: float = 1.0) -> None:
        """Add factor × ∂(this goal's loss)/∂(quantities) to ``out``."""
        w = factor * self.weight
        unit = self.unit
        self._add((self._offsets(q) / unit) * (2.0 * w / len(self.index) / unit), out)

    def report(
        self, before: Quantities, after: Quantities, loss_before: float, loss_after: float
    ) -> dict[str, Any]:
        """The goal's line of a result: kind, weight, loss terms, worst error before and after
        (model units, and relative: divided by the goal's ``scale``, named ``scale_name``)."""
        return {
            "goal": self.number,
            "kind": self.kind,
            "weight": self.weight,
            "items": int(len(self.index)),
            "loss_initial": float(loss_before),
            "loss": float(loss_after),
            "worst_initial": self.worst(before),
            "worst": self.worst(after),
            "scale": self.unit,
            "scale_name": self.scale_name,
            "relative_worst_initial": self.worst(before) / self.unit,
            "relative_worst": self.worst(after) / self.unit,
        }

    # ------------------------------------------------- as least-squares residuals
    @property
    def n_residuals(self) -> int:
        """Length of :meth:`residuals`: one per item (and axis)."""
        return len(self.index)

    def _root(self) -> float:
        return float(np.sqrt(self.weight / len(self.index))) / self.unit

    def residuals(self, q: Quantities) -> np.ndarray:
        """(r,) residuals whose squares sum to this goal's term: √(weight / items) × offset."""
        return self._root() * self._offsets(q).ravel()

    def residual_tangent(self, dq: Quantities) -> np.ndarray:
        """(r,) change of :meth:`residuals` for a change ``dq`` of the quantities."""
        return self._root() * self._offsets(dq, linear=True).ravel()

    def add_residual_cotangent(self, u: np.ndarray, out: Quantities) -> None:
        """Add (∂ residuals / ∂ quantities)ᵀ u to ``out`` (u of shape (..., r))."""
        self._add_residual(self._root() * u, out)

    def _add_residual(self, c: np.ndarray, out: Quantities) -> None:
        self._add(c, out)


# ------------------------------------------------------------------ coordinates
@dataclass(frozen=True, kw_only=True, eq=False)
class _CoordinateGoal(Goal):
    """A goal on a coordinate array (positions or reactions) of particles along axes."""

    keys: ClassVar[frozenset[str]] = frozenset({"particles", "axes", "target"})
    _field: ClassVar[str] = "positions"
    particles: Any = None
    axes: Any = None
    target: Any

    def _particles(self, entry: dict, model: Model, label: str) -> np.ndarray:
        return particles_of(entry, model, label, "free")

    def _resolve(self, entry, model, label, targets):
        particles = self._particles(entry, model, label)
        axes = axes_of(entry, label)
        self._check(model, particles, axes, label)
        target = _target(entry, (len(particles), len(axes)), label, targets)
        return particles, axes, target

    def _check(self, model: Model, particles: np.ndarray, axes: np.ndarray, label: str) -> None:
        """Refuse items the goal cannot read (none for positions)."""

    def _offsets(self, q, linear=False):
        i, a = self.index, self.axis_index
        return getattr(q, self._field)[i[:, None], a[None, :]] - (0.0 if linear else self.target)

    def errors(self, q):
        e = self._offsets(q)
        return np.sqrt(np.einsum("ka,ka->k", e, e))

    @property
    def n_residuals(self) -> int:
        return len(self.index) * len(self.axis_index)

    def _add(self, c, out):
        i, a = self.index, self.axis_index
        getattr(out, self._field)[i[:, None], a[None, :]] += c

    def _add_residual(self, c, out):
        i, a = self.index, self.axis_index
        c = c.reshape(c.shape[:-1] + (len(i), len(a)))
        getattr(out, self._field)[..., i[:, None], a[None, :]] += c


@dataclass(frozen=True, kw_only=True, eq=False)
class TargetPosition(_CoordinateGoal):
    """Particles at target coordinates.

    Parameters
    ----------
    particles : selection, optional
        Indices, ``"all"``, ``"free"`` (default) or ``{"group": NAME}``.
    axes : str, optional
        The axes the target gives, e.g. ``"z"`` or ``"xy"`` (default ``"xyz"``).
    target : number, (k,) or (k, a) array, or str
        The target coordinates (a string names a JSON file beside a goals file);
        once bound, the (k, a) array.
    weight : float
    """

    kind: ClassVar[str] = "position"


@dataclass(frozen=True, kw_only=True, eq=False)
class TargetHeight(TargetPosition):
    """Particles at target heights: a position goal along z.

    >>> TargetHeight(particles=[9, 26], target=[-3.0, -3.75]).entry()
    {'kind': 'position', 'particles': [9, 26], 'axes': 'z', 'target': [-3.0, -3.75]}
    """

    axes: Any = field(default="z", init=False)


@dataclass(frozen=True, kw_only=True, eq=False)
class TargetReaction(_CoordinateGoal):
    """Support reactions of target size along axes.

    Parameters
    ----------
    particles : selection, optional
        Restrained particles (default: every support).
    axes : str, optional
        Default ``"xyz"``; each axis must be restrained at each particle.
    target : number, (k,) or (k, a) array, or str
    weight : float
    """

    kind: ClassVar[str] = "reaction"
    _field: ClassVar[str] = "reactions"
    scale_name: ClassVar[str] = "mean member force"

    def scale(self, model: Model) -> float:
        """The mean member force (:func:`force_scale`)."""
        return force_scale(model)

    def _particles(self, entry, model, label):
        if "particles" in entry:
            return particles_of(entry, model, label, None)
        particles = np.flatnonzero(model.fixed.any(axis=1))
        if not len(particles):
            raise ModelError(f"{label}: the model has no supports")
        return particles

    def _check(self, model, particles, axes, label):
        held = model.fixed[particles[:, None], axes[None, :]]
        if not held.all():
            p, a = np.argwhere(~held)[0]
            raise ModelError(
                f"{label}: particle {int(particles[p])} is not restrained along "
                f"{'xyz'[int(axes[a])]}, so it has no reaction there"
            )


# ---------------------------------------------------------------------- springs
_NO_AXES = np.zeros(0, np.int64)


@dataclass(frozen=True, kw_only=True, eq=False)
class _SpringGoal(Goal):
    """A goal on the forces or the lengths of springs, one target each."""

    keys: ClassVar[frozenset[str]] = frozenset({"springs", "group", "target"})
    _field: ClassVar[str] = "forces"
    springs: Any = None
    group: Any = None
    target: Any

    def _resolve(self, entry, model, label, targets):
        springs = springs_of_selection(entry, model, label)
        target = _target(entry, (len(springs), 1), label, targets)
        self._check_target(target, label)
        return springs, _NO_AXES, target

    def _check_target(self, target: np.ndarray, label: str) -> None:
        """Refuse targets the kind cannot take (none for forces)."""

    def _offsets(self, q, linear=False):
        return getattr(q, self._field)[self.index] - (0.0 if linear else self.target[:, 0])

    def _add(self, c, out):
        getattr(out, self._field)[..., self.index] += c


@dataclass(frozen=True, kw_only=True, eq=False)
class TargetForce(_SpringGoal):
    """Springs carrying a target axial force (+ tension).

    Parameters
    ----------
    springs : selection, optional
        Indices, ``"all"`` (default) or ``{"group": NAME}``.
    group : str, optional
        Short for ``springs={"group": NAME}``.
    target : number, (k,) array or str
        Once bound, the (k, 1) array.
    weight : float
    """

    kind: ClassVar[str] = "force"
    scale_name: ClassVar[str] = "mean member force"

    def scale(self, model: Model) -> float:
        """The mean member force (:func:`force_scale`)."""
        return force_scale(model)


@dataclass(frozen=True, kw_only=True, eq=False)
class TargetLength(_SpringGoal):
    """Springs of a target length (>= 0); arguments as :class:`TargetForce`."""

    kind: ClassVar[str] = "length"
    _field: ClassVar[str] = "lengths"

    def _check_target(self, target, label):
        if np.any(target < 0):
            raise ModelError(f"{label}: a target length must be >= 0")


@dataclass(frozen=True, kw_only=True, eq=False)
class _EqualGoal(Goal):
    """Springs whose forces (or lengths) equal their mean: two or more springs."""

    keys: ClassVar[frozenset[str]] = frozenset({"springs", "group"})
    _field: ClassVar[str] = "forces"
    _too_few: ClassVar[str] = "equal forces need two or more springs"
    springs: Any = None
    group: Any = None

    def _resolve(self, entry, model, label, targets):
        springs = springs_of_selection(entry, model, label)
        if len(springs) < 2:
            raise ModelError(f"{label}: {self._too_few}")
        return springs, _NO_AXES, None

    def _offsets(self, q, linear=False):
        values = getattr(q, self._field)[self.index]
        return values - values.mean()

    def _add(self, c, out):  # Σ offsets = 0, so the mean's derivative drops out
        getattr(out, self._field)[..., self.index] += c

    def _add_residual(self, c, out):
        self._add(c - c.mean(axis=-1, keepdims=True), out)  # the mean is taken from every item


@dataclass(frozen=True, kw_only=True, eq=False)
class EqualForce(_EqualGoal):
    """Springs carrying one force, whichever it is (each its offset from their mean).

    Parameters
    ----------
    springs : selection, optional
        Two or more springs (default ``"all"``).
    group : str, optional
        Short for ``springs={"group": NAME}``.
    weight : float
    """

    kind: ClassVar[str] = "equal_force"
    scale_name: ClassVar[str] = "mean member force"

    def scale(self, model: Model) -> float:
        """The mean member force (:func:`force_scale`)."""
        return force_scale(model)


@dataclass(frozen=True, kw_only=True, eq=False)
class EqualLength(_EqualGoal):
    """Springs of one length, whichever it is; arguments as :class:`EqualForce`."""

    kind: ClassVar[str] = "equal_length"
    _field: ClassVar[str] = "lengths"
    _too_few: ClassVar[str] = "equal lengths need two or more springs"


@dataclass(frozen=True, kw_only=True, eq=False)
class LoadPath(Goal):
    """The load path Σ |N|·l over springs, minimised (weight × it enters the loss).

    Not a sum of squares: the ``least-squares`` method refuses it.

    Parameters
    ----------
    springs : selection, optional
        Default ``"all"``.
    group : str, optional
        Short for ``springs={"group": NAME}``.
    weight : float
    """

    kind: ClassVar[str] = "load_path"
    scale_name: ClassVar[str] = "mean member force × span"
    keys: ClassVar[frozenset[str]] = frozenset({"springs", "group"})
    measures_error: ClassVar[bool] = False
    is_least_squares: ClassVar[bool] = False
    springs: Any = None
    group: Any = None

    def _resolve(self, entry, model, label, targets):
        return springs_of_selection(entry, model, label), _NO_AXES, None

    def scale(self, model: Model) -> float:
        """The mean member force × the span: a force times a length."""
        return force_scale(model) * span(model)

    def errors(self, q):
        """Each spring's |N|·l."""
        i = self.index
        return np.abs(q.forces[i]) * q.lengths[i]

    def worst(self, q):
        """The load path itself."""
        i = self.index
        return float(np.sum(np.abs(q.forces[i]) * q.lengths[i]))

    def loss(self, q):
        return self.weight * self.worst(q) / self.unit

    def add_cotangent(self, q, out, factor=1.0):
        w = factor * self.weight / self.unit
        i = self.index
        out.forces[i] += w * np.sign(q.forces[i]) * q.lengths[i]
        out.lengths[i] += w * np.abs(q.forces[i])

    def _root(self):
        raise ModelError(f"{self.label}: a load path is not a sum of squares")


#: The goal classes a goals file names, in the order its messages list them.
GOAL_TYPES: tuple[type[Goal], ...] = (
    TargetPosition, TargetForce, TargetLength, EqualForce, EqualLength, TargetReaction, LoadPath,
)  # fmt: skip
GOAL_KINDS = tuple(t.kind for t in GOAL_TYPES)


def span(model: Model) -> float:
    """The model's length scale: the largest extent of its supports' bounding box.

    The particles restrained on any axis are the supports; with fewer than two, the
    bounding box of every particle is taken. A box of no extent (a single point)
    gives 1.

    >>> import funicular
    >>> span(funicular.examples.chain(4))  # supports at x = 0 and x = 10
    10.0
    """
    x = np.asarray(model.positions, float)
    held = np.asarray(model.fixed).any(axis=1)
    if held.sum() >= 2:
        x = x[held]
    if not len(x):
        return 1.0
    extent = float(np.max(x.max(axis=0) - x.min(axis=0)))
    return extent if extent > 0 and np.isfinite(extent) else 1.0


def force_scale(model: Model) -> float:
    """The model's force scale: the mean |N| of its members in its own equilibrium.

    The equilibrium is that of the model as drawn (the start of an optimisation),
    so the scale stays fixed while the optimiser changes the parameters. Where that
    mean is zero or no equilibrium is found, the load per particle
    Σ |m_i g + P_i| / n is taken, and 1 when there is no load either. The last
    model's scale is remembered, so binding many goals solves once.

    >>> import funicular
    >>> m = funicular.examples.chain(4)
    >>> r = funicular.solve(m)
    >>> bool(np.isclose(force_scale(m), np.abs(r.forces).mean()))
    True
    """
    key = _model_key(model)
    if _FORCE_SCALE and _FORCE_SCALE[0] == key:
        return _FORCE_SCALE[1]
    value = _mean_member_force(model)
    if not (value > 0 and np.isfinite(value)):
        n = model.n_particles
        total = float(np.sum(np.linalg.norm(model.external_forces, axis=1))) if n else 0.0
        value = total / n if total > 0 and np.isfinite(total) else 1.0
    _FORCE_SCALE[:] = [key, value]
    return value


_FORCE_SCALE: list = []  # [key, scale] of the last model asked


def _model_key(model: Model) -> bytes:
    """A digest of every array the equilibrium depends on."""
    h = hashlib.blake2b(digest_size=16)
    for name in (
        "positions", "fixed", "masses", "gravity", "loads", "springs_ends",
        "springs_rest_lengths", "springs_stiffness", "springs_EA", "springs_force_density",
        "springs_behavior",
    ):  # fmt: skip
        a = np.ascontiguousarray(getattr(model, name))
        h.update(name.encode() + str(a.dtype).encode() + str(a.shape).encode() + a.tobytes())
    return h.digest()


def _mean_member_force(model: Model) -> float:
    if not model.n_springs:
        return 0.0
    from ..solvers.static import solve

    try:
        return float(np.abs(solve(model).forces).mean())
    except (ModelError, SolverError):
        return 0.0


def _target(entry: dict, shape: tuple[int, int], label: str, targets: Any) -> np.ndarray:
    value = entry.get("target")
    if "target" not in entry:
        raise ModelError(f"{label}: missing 'target'")
    if isinstance(value, str):
        if targets is None:
            raise ModelError(
                f"{label}: target {value!r} names a file, which only a goals file read from "
                "disk can do"
            )
        value = targets(value, label)
    return target_of(value, shape, label)
