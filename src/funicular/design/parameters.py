"""Design parameters: which model values the optimiser may change, and their bounds.

One class per kind: :class:`RestLength`, :class:`ForceDensity`, :class:`Stiffness`
(springs), :class:`SupportPosition` and :class:`Load` (particle axes), each with its
bounds ``min`` and ``max``. A goals file's parameter entry names a kind and a
selection::

    {"kind": "rest_length", "springs": "all", "min": 0.5, "max": 2.0}
    {"kind": "force_density", "springs": [0, 1, 2], "min": -20.0, "max": -0.01}
    {"kind": "stiffness", "group": "ribs", "min": 1e3, "max": 1e5, "shared": true}
    {"kind": "support", "particles": [0, 12], "axes": "z", "min": -1.0, "max": 1.0}
    {"kind": "load", "particles": "free", "axes": "z", "min": -5.0, "max": 0.0}

and in Python::

    RestLength(springs="all", min=0.5, max=2.0)
    SupportPosition(particles=[0, 12], axes="z", min=-1.0, max=1.0)

Each selected spring (or particle axis) is one *slot*; a shared entry ties all its
slots to one value. The optimiser sees only the flat vector ``p`` of the entries'
values, in order; :class:`Parameters` maps it onto the model's arrays
(:class:`Values`) and pulls gradients with respect to the slots back onto ``p``.
Each class knows which model array it changes (:meth:`Parameter.read`,
:meth:`Parameter.write`) and how the equilibrium's forces depend on it (its
hooks for the adjoint, :mod:`funicular.design.adjoint`).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from ..elements import springs_without
from ..errors import ModelError
from ..model import Model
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
    "PARAMETER_KINDS",
    "PARAMETER_TYPES",
    "ForceDensity",
    "Load",
    "Parameter",
    "Parameters",
    "RestLength",
    "Stiffness",
    "SupportPosition",
    "Values",
    "model_with",
    "values_of",
]


class Values(NamedTuple):
    """The model values a forward solve takes (structure of arrays).

    Attributes
    ----------
    rest : (m,) float
        Rest lengths (0 for force-density springs).
    stiffness : (m,) float
        Stiffness k of ordinary springs given by k (NaN elsewhere).
    ea : (m,) float
        Axial rigidity EA of springs given by it (k = EA / rest length; NaN elsewhere).
    q : (m,) float
        Force densities of force-density springs (NaN elsewhere).
    positions : (n, 3) float
        Coordinates: the restrained ones are the supports; free ones are a start.
    loads : (n, 3) float
        Point loads (weights come from the masses and gravity on top).
    """

    rest: np.ndarray
    stiffness: np.ndarray
    ea: np.ndarray
    q: np.ndarray
    positions: np.ndarray
    loads: np.ndarray

    @property
    def k(self) -> np.ndarray:
        """(m,) effective stiffness: k, EA / L or q."""
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(np.isnan(self.ea), self.stiffness, self.ea / self.rest)
        return np.where(np.isnan(self.q), k, self.q)


def values_of(model: Model) -> Values:
    """The :class:`Values` of ``model`` (copies)."""
    return Values(
        rest=model.springs_rest_lengths.copy(),
        stiffness=model.springs_stiffness.copy(),
        ea=model.springs_EA.copy(),
        q=model.springs_force_density.copy(),
        positions=model.positions.copy(),
        loads=model.loads.copy(),
    )


def model_with(model: Model, values: Values, positions: np.ndarray | None = None) -> Model:
    """A copy of ``model`` holding ``values`` (and the free coordinates of ``positions``)."""
    x = values.positions
    if positions is not None:
        x = np.where(model.fixed, values.positions, positions)
    return model.replace(
        validate=False,  # the parameters' bounds keep the values valid
        springs_rest_lengths=values.rest,
        springs_stiffness=values.stiffness,
        springs_EA=values.ea,
        springs_force_density=values.q,
        positions=np.array(x, dtype=float),
        loads=values.loads,
    )


@dataclass(frozen=True, kw_only=True, eq=False)
class Parameter(BoundedItem, ABC):
    """One parameter entry: the model values of its selection, within bounds.

    A subclass sets :attr:`kind` (the goals file's name) and implements the
    selection (:meth:`_select`), :meth:`read`, :meth:`write`, and the adjoint's
    hooks :meth:`gradient` and :meth:`tangent`.

    Attributes
    ----------
    min, max : float, optional
        Bounds (none when not given).
    shared : bool
        One value for every slot.
    """

    family: ClassVar[str] = "parameter"
    #: Dimensions of a slot's model array after the leading batch axes (m,) or (n, 3).
    rank: ClassVar[int] = 1
    shared: Any = False

    # ---------------------------------------------------------- building
    def entry(self) -> dict[str, Any]:
        """This parameter as a ``funicular-goals`` entry (fields left at None left out)."""
        out = super().entry()
        if self.shared is not False:
            out["shared"] = self.shared
        return out

    @classmethod
    def from_entry(cls, number: int, entry: dict, model: Model) -> Parameter:
        """A bound parameter of this class from a goals-file ``entry`` (its kind read)."""
        label = f"parameter {number} ({cls.kind})"
        check_keys(entry, {"kind", "min", "max", "shared"} | set(cls.keys), label)
        parameter = cls.spec(entry)
        index, axis = parameter._select(entry, model, label)
        lower, upper = bounds_of(entry, label)
        lower, upper = parameter._default_bounds(model, index, entry, lower, upper, label)
        lower = parameter._floor(model, index, lower, upper, label)
        shared = entry.get("shared", False)
        if not isinstance(shared, bool):
            raise ModelError(f"{label}: 'shared' must be true or false, got {shared!r}")
        lower, upper = _bound_value(lower, shared), _bound_value(upper, shared)
        bound = Slots(number, index, axis, lower, upper)
        object.__setattr__(parameter, "_bound", bound)
        return parameter

    def _default_bounds(self, model, index, entry, lower, upper, label):
        """The bounds where the entry gives none (open for most kinds)."""
        return lower, upper

    @abstractmethod
    def _select(self, entry: dict, model: Model, label: str) -> tuple[np.ndarray, np.ndarray]:
        """(index, axis) of the slots ``entry`` selects on ``model``."""

    def _floor(self, model: Model, index: np.ndarray, lower: float, upper: float, label: str):
        """The lower bound the kind takes (a positive value keeps it above 0)."""
        return lower

    @property
    def size(self) -> int:
        """Number of entries of ``p`` this parameter holds."""
        return 1 if self.shared else len(self.index)

    # ------------------------------------------------------------ values
    @abstractmethod
    def read(self, values: Values) -> np.ndarray:
        """The slots' current values (k,)."""

    @abstractmethod
    def write(self, arrays: dict[str, np.ndarray], v: np.ndarray) -> None:
        """Set the slots to ``v`` in ``arrays`` (the fields of :class:`Values`, copies)."""

    @abstractmethod
    def take(self, g: np.ndarray) -> np.ndarray:
        """The slots' part (..., k) of an array over the model's values (..., m) or (..., n, 3)."""

    @abstractmethod
    def put(self, out: np.ndarray, v: np.ndarray) -> None:
        """Add ``v`` (k,) onto the slots of ``out``, an array over the model's values."""

    @classmethod
    @abstractmethod
    def zeros(cls, n: int, m: int) -> np.ndarray:
        """A zero array over the model's values of this kind."""

    @abstractmethod
    def where(self, i: int, a: int) -> str:
        """A slot in words (``spring 3``, ``particle 5 along z``)."""

    @abstractmethod
    def selection(self) -> dict[str, Any]:
        """The slots as a result file lists them."""

    # ------------------------------------------------------- the adjoint
    @classmethod
    @abstractmethod
    def gradient(cls, adjoint: Any) -> np.ndarray:
        """A loss's gradient by every model value of this kind, from the adjoint's pieces.

        ``adjoint`` is :class:`funicular.design.adjoint.Pieces`: the equilibrium, its
        values, the adjoint solution and the force factor N̄ + uᵀ(w_j − w_i).
        """

    @classmethod
    @abstractmethod
    def tangent(cls, change: np.ndarray, state: Any, values: Values, parts: dict) -> None:
        """Add a change of this kind's values to the linearised equilibrium's ``parts``.

        ``parts`` holds ``"force"`` (∂N/∂p δp at the fixed geometry, (..., m)),
        ``"load"`` ((..., n, 3)) and ``"support"`` (moved restrained coordinates).
        """


# ------------------------------------------------------------------ springs
@dataclass(frozen=True, kw_only=True, eq=False)
class _SpringParameter(Parameter):
    """A value of each selected spring."""

    keys: ClassVar[frozenset[str]] = frozenset({"springs", "group"})
    springs: Any = None
    group: Any = None

    def _select(self, entry, model, label):
        springs = springs_of_selection(entry, model, label)
        self._check(model, springs, label)
        return springs, np.zeros(len(springs), np.int64)

    def _check(self, model: Model, springs: np.ndarray, label: str) -> None:
        fd = springs_without(model, self.kind)[springs]  # its kind has no such value
        if fd.any():
            s = int(springs[np.argmax(fd)])
            raise ModelError(
                f"{label}: spring {s} is a force-density spring (it has no "
                f"{self.kind.replace('_', ' ')}; use 'force_density')"
            )

    def take(self, g):
        return g[..., self.index]

    def put(self, out, v):
        out[self.index] += v

    @classmethod
    def zeros(cls, n, m):
        return np.zeros((m,))

    def where(self, i, a):
        return f"spring {i}"

    def selection(self):
        return {"springs": self.index.tolist()}

    @staticmethod
    @abstractmethod
    def force_derivative(state: Any, values: Values) -> np.ndarray:
        """∂N/∂(value) of every spring at the fixed geometry (m,)."""

    @classmethod
    def gradient(cls, adjoint):
        return cls.force_derivative(adjoint.state, adjoint.values) * adjoint.factor

    @classmethod
    def tangent(cls, change, state, values, parts):
        part = cls.force_derivative(state, values) * change
        parts["force"] = part if parts.get("force") is None else parts["force"] + part


@dataclass(frozen=True, kw_only=True, eq=False)
class _PositiveSpringParameter(_SpringParameter):
    """A spring value that must stay positive: an open lower bound is a small floor."""

    def _floor(self, model, index, lower, upper, label):
        if np.any(np.asarray(upper) <= 0):
            raise ModelError(
                f"{label}: max must be > 0 (a {self.kind.replace('_', ' ')} is positive)"
            )
        if np.ndim(lower):  # one default bound per slot: a ratio of a positive value
            return lower
        if not np.isfinite(lower) or lower <= 0:
            now = self.read(values_of(model), index)
            floor = 1e-6 * float(np.min(now, initial=np.inf)) if len(now) else 1e-12
            lower = max(lower, floor) if np.isfinite(lower) else floor
        return lower


@dataclass(frozen=True, kw_only=True, eq=False)
class RestLength(_PositiveSpringParameter):
    """The rest lengths of springs (given by k or EA).

    Parameters
    ----------
    springs : selection, optional
        Indices, ``"all"`` (default) or ``{"group": NAME}``.
    group : str, optional
        Short for ``springs={"group": NAME}``.
    min, max : float, optional
        Bounds for every slot. Where one is not given, each spring's bound is
        ``min_ratio`` (``max_ratio``) × its drawn rest length (a shared entry: × their
        mean), which keeps members physical.
    min_ratio, max_ratio : float, optional
        Default 0.1 and 10: a rest length between a tenth and ten times its drawn value.
    shared : bool
        One rest length for every selected spring.

    >>> import funicular
    >>> m = funicular.examples.chain(4)
    >>> p = RestLength().bind(m)
    >>> p.lower, p.upper   # every drawn rest length is 1.2
    (0.12, 12.0)
    """

    kind: ClassVar[str] = "rest_length"
    keys: ClassVar[frozenset[str]] = frozenset({"springs", "group", "min_ratio", "max_ratio"})
    min_ratio: Any = None
    max_ratio: Any = None

    def _default_bounds(self, model, index, entry, lower, upper, label):
        ratios = []
        for key, default in (("min_ratio", 0.1), ("max_ratio", 10.0)):
            v = entry.get(key)
            v = default if v is None else v
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf:
                raise ModelError(f"{label}: {key!r} must be a finite number > 0, got {v!r}")
            ratios.append(float(v))
        if ratios[0] > ratios[1]:
            raise ModelError(f"{label}: min_ratio {ratios[0]:g} > max_ratio {ratios[1]:g}")
        drawn = self.read(values_of(model), index)
        if entry.get("shared", False) is True:
            drawn = np.full(len(drawn), float(np.mean(drawn)) if len(drawn) else 1.0)
        if entry.get("min") is None:
            lower = ratios[0] * drawn
        if entry.get("max") is None:
            upper = ratios[1] * drawn
        lo, hi = np.broadcast_to(lower, drawn.shape), np.broadcast_to(upper, drawn.shape)
        if np.any(lo > hi):
            bad = int(np.argmax(lo > hi))
            raise ModelError(
                f"{label}: spring {int(index[bad])}: min {lo[bad]:g} > max {hi[bad]:g} "
                "(a default bound is a ratio of its drawn rest length)"
            )
        return lower, upper

    def read(self, values, index=None):
        return values.rest[self.index if index is None else index]

    def write(self, arrays, v):
        arrays["rest"][self.index] = v

    @staticmethod
    def force_derivative(state, values):
        """−k, or −EA·l/L² for springs given by EA; 0 when slack."""
        with np.errstate(divide="ignore", invalid="ignore"):
            by_ea = values.ea * state.lengths / values.rest**2
        dn = np.where(np.isnan(values.ea), values.k, by_ea)
        return np.where(state.active, -dn, 0.0)


@dataclass(frozen=True, kw_only=True, eq=False)
class Stiffness(_PositiveSpringParameter):
    """The stiffnesses k of springs (a spring given by EA is written back as EA = k·L).

    Arguments as :class:`RestLength` (the floor from the smallest stiffness).
    """

    kind: ClassVar[str] = "stiffness"

    def read(self, values, index=None):
        return values.k[self.index if index is None else index]

    def write(self, arrays, v):
        arrays["stiffness"][self.index] = v
        arrays["ea"][self.index] = np.nan

    @staticmethod
    def force_derivative(state, values):
        """The extension l − L of active springs."""
        return np.where(state.active, state.lengths - values.rest, 0.0)


@dataclass(frozen=True, kw_only=True, eq=False)
class ForceDensity(_SpringParameter):
    """The force densities q = N / l of force-density springs.

    Arguments as :class:`RestLength` (no floor: a force density may have any sign).
    """

    kind: ClassVar[str] = "force_density"

    def _check(self, model, springs, label):
        other = springs_without(model, self.kind)[springs]  # not force-density members
        if other.any():
            s = int(springs[np.argmax(other)])
            raise ModelError(
                f"{label}: spring {s} is not a force-density spring (the model gives it "
                "a stiffness or EA; a force-density parameter needs 'force_density' there)"
            )

    def read(self, values, index=None):
        return values.q[self.index if index is None else index]

    def write(self, arrays, v):
        arrays["q"][self.index] = v

    @staticmethod
    def force_derivative(state, values):
        """The lengths l."""
        return state.lengths


# ---------------------------------------------------------------- particles
@dataclass(frozen=True, kw_only=True, eq=False)
class _ParticleParameter(Parameter):
    """A value of each selected particle along each named axis."""

    keys: ClassVar[frozenset[str]] = frozenset({"particles", "axes"})
    rank: ClassVar[int] = 2
    particles: Any = None
    axes: Any = None

    def _select(self, entry, model, label):
        particles = particles_of(entry, model, label)
        axes = axes_of(entry, label)
        index, axis = np.repeat(particles, len(axes)), np.tile(axes, len(particles))
        self._check(model, index, axis, label)
        return index, axis

    def _check(self, model: Model, index: np.ndarray, axis: np.ndarray, label: str) -> None:
        """Refuse slots the kind cannot change (none for loads)."""

    def take(self, g):
        return g[..., self.index, self.axis]

    def put(self, out, v):
        out[self.index, self.axis] += v

    @classmethod
    def zeros(cls, n, m):
        return np.zeros((n, 3))

    def where(self, i, a):
        return f"particle {i} along {'xyz'[a]}"

    def selection(self):
        return {"particles": self.index.tolist(), "axes": ["xyz"[a] for a in self.axis.tolist()]}


@dataclass(frozen=True, kw_only=True, eq=False)
class SupportPosition(_ParticleParameter):
    """Restrained coordinates of supports: the optimiser moves them.

    Parameters
    ----------
    particles : selection, optional
        Supports (default ``"free"``, which a support parameter refuses: name them).
    axes : str, optional
        Each must be restrained at each particle (default ``"xyz"``).
    min, max : float, optional
    shared : bool
    """

    kind: ClassVar[str] = "support"

    def _check(self, model, index, axis, label):
        held = model.fixed[index, axis]
        if not held.all():
            bad = int(np.argmin(held))
            raise ModelError(
                f"{label}: particle {int(index[bad])} is not restrained along "
                f"{'xyz'[int(axis[bad])]} (a support parameter moves a restrained coordinate)"
            )

    def read(self, values):
        return values.positions[self.index, self.axis]

    def write(self, arrays, v):
        arrays["positions"][self.index, self.axis] = v

    @classmethod
    def gradient(cls, adjoint):
        state, fixed = adjoint.state, adjoint.fixed
        return np.where(fixed, adjoint.xbar - state.product(adjoint.lam), 0.0)

    @classmethod
    def tangent(cls, change, state, values, parts):
        parts["support"] = change


@dataclass(frozen=True, kw_only=True, eq=False)
class Load(_ParticleParameter):
    """Point loads on particles along axes.

    Parameters
    ----------
    particles : selection, optional
        Default ``"free"``.
    axes : str, optional
        Default ``"xyz"``.
    min, max : float, optional
    shared : bool
    """

    kind: ClassVar[str] = "load"

    def read(self, values):
        return values.loads[self.index, self.axis]

    def write(self, arrays, v):
        arrays["loads"][self.index, self.axis] = v

    @classmethod
    def gradient(cls, adjoint):
        return -adjoint.w

    @classmethod
    def tangent(cls, change, state, values, parts):
        parts["load"] = change


#: The parameter classes a goals file names, in the order its messages list them.
PARAMETER_TYPES: tuple[type[Parameter], ...] = (
    RestLength, ForceDensity, Stiffness, SupportPosition, Load,
)  # fmt: skip
PARAMETER_KINDS = tuple(t.kind for t in PARAMETER_TYPES)


class Parameters:
    """All parameter entries of a design, and the map between ``p`` and the model values.

    ``entries`` are bound parameters (:meth:`Parameter.bind`); no slot may be named
    twice.
    """

    def __init__(self, entries: list[Parameter], model: Model) -> None:
        _check_distinct(entries)
        self.entries = entries
        self.n_particles = model.n_particles
        self.n_springs = model.n_springs
        offsets = np.cumsum([0] + [e.size for e in entries])
        self.offsets = offsets
        self.size = int(offsets[-1])
        self._owner = [
            offsets[i] + (np.zeros(len(e.index), np.int64) if e.shared else np.arange(e.size))
            for i, e in enumerate(entries)
        ]

    def initial(self, model: Model) -> np.ndarray:
        """``p`` read from ``model`` (a shared entry starts at its slots' mean), within bounds."""
        base = values_of(model)
        p = np.empty(self.size)
        for e, owner in zip(self.entries, self._owner, strict=True):
            current = e.read(base)
            if e.shared:
                p[owner[0]] = float(np.mean(current))
            else:
                p[owner] = current
        return np.clip(p, self.lower, self.upper)

    @property
    def lower(self) -> np.ndarray:
        return np.concatenate([np.full(e.size, e.lower) for e in self.entries] or [np.zeros(0)])

    @property
    def upper(self) -> np.ndarray:
        return np.concatenate([np.full(e.size, e.upper) for e in self.entries] or [np.zeros(0)])

    def bounds(self) -> list[tuple[float | None, float | None]]:
        """Bounds as SciPy takes them (None for an open side)."""
        return [
            (None if not np.isfinite(lo) else float(lo), None if not np.isfinite(hi) else float(hi))
            for lo, hi in zip(self.lower, self.upper, strict=True)
        ]

    def apply(self, base: Values, p: np.ndarray) -> Values:
        """``base`` with every slot set from ``p``."""
        arrays = {name: a.copy() for name, a in base._asdict().items()}
        for e, owner in zip(self.entries, self._owner, strict=True):
            e.write(arrays, p[owner])
        return Values(**arrays)

    def written(self, model: Model, values: Values) -> Values:
        """``values`` as the model file stores them: a stiffness on an EA spring as EA = k·L."""
        on_ea = ~np.isnan(model.springs_EA) & np.isnan(values.ea)
        ea = np.where(on_ea, values.stiffness * values.rest, values.ea)
        stiffness = np.where(on_ea, np.nan, values.stiffness)
        return values._replace(stiffness=stiffness, ea=ea)

    def pull(self, slot_gradients: dict[type, np.ndarray]) -> np.ndarray:
        """Gradient on ``p`` from gradients on the model values.

        ``slot_gradients`` maps each parameter class present to its gradient over the
        model's values, (..., m) or (..., n, 3); a leading batch shape is kept.
        """
        kind, first = next(iter(slot_gradients.items()))
        out = np.zeros(first.shape[: -kind.rank] + (self.size,))
        for e, owner in zip(self.entries, self._owner, strict=True):
            part = e.take(slot_gradients[type(e)])
            if e.shared:
                out[..., owner[0]] = part.sum(axis=-1)
            else:
                out[..., owner] = part
        return out

    def push(self, v: np.ndarray) -> dict[type, np.ndarray]:
        """Changes of the model values for a change ``v`` of ``p``: the transpose of :meth:`pull`.

        Returns ``class -> (m,)`` for spring kinds and ``class -> (n, 3)`` for support
        and load, for the kinds present in order (zero on slots no entry names).
        """
        v = np.asarray(v, float)
        out: dict[type, np.ndarray] = {}
        for e, owner in zip(self.entries, self._owner, strict=True):
            if type(e) not in out:
                out[type(e)] = e.zeros(self.n_particles, self.n_springs)
            e.put(out[type(e)], v[owner])  # no slot is named twice (checked on building)
        return out

    def kinds(self) -> set[type]:
        """The parameter classes present (the adjoint computes only those)."""
        return {type(e) for e in self.entries}

    def table(self, p: np.ndarray) -> list[dict[str, Any]]:
        """Per entry: its kind, selection and values (for reports and result files)."""
        out = []
        for e, owner in zip(self.entries, self._owner, strict=True):
            item: dict[str, Any] = {"kind": e.kind, **e.selection()}
            item["values"] = p[owner[:1]].tolist() if e.shared else p[owner].tolist()
            if e.shared:
                item["shared"] = True
            lo, hi = e.lower, e.upper
            item["min"], item["max"] = _bound_shown(lo), _bound_shown(hi)
            at = np.zeros(len(owner), bool)
            scale = np.maximum(1.0, np.abs(p[owner]))
            at |= np.isfinite(lo) & (p[owner] <= lo + 1e-9 * scale)
            at |= np.isfinite(hi) & (p[owner] >= hi - 1e-9 * scale)
            item["at_bounds"] = int(at[:1].sum() if e.shared else at.sum())
            out.append(item)
        return out


def _bound_value(value: Any, shared: bool) -> float | np.ndarray:
    """A bound as one number, or one per slot (a shared entry takes the first)."""
    a = np.asarray(value, float)
    if a.ndim == 0:
        return float(a)
    if shared or np.all(a == a[0]):
        return float(a[0])
    return a


def _bound_shown(value: Any) -> Any:
    """A bound as a result file lists it: a number, one per slot, or None when open."""
    if np.ndim(value):
        return np.asarray(value, float).tolist()
    return float(value) if np.isfinite(value) else None


def _check_distinct(entries: list[Parameter]) -> None:
    """No slot of one kind is named twice (within an entry or across entries)."""
    seen: dict[tuple, int] = {}
    for e in entries:
        for i, a in zip(e.index.tolist(), e.axis.tolist(), strict=True):
            key = (type(e), i, a)
            if key in seen:
                first = seen[key]
                raise ModelError(
                    f"{e.label}: {e.where(i, a)} is already a parameter"
                    + (f" of parameter {first}" if first != e.number else " (listed twice)")
                )
            seen[key] = e.number
