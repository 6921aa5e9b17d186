"""Reading the items of a goals file: kinds, selections, axes, bounds and targets.

Selections name springs or particles: a list of indices, ``"all"``, ``"free"``
(particles not restrained on every axis: all but the supports) or
``{"group": NAME}`` (the springs of a group, or the particles at their ends).
Every problem is a :class:`ModelError` that names the item, e.g.
``goal 3 (force): spring 130 is out of range (the model has 120 springs)``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, NamedTuple

import numpy as np

from .._validate import is_number
from ..errors import ModelError
from ..model import Model

__all__ = [
    "BoundedItem",
    "Item",
    "Slots",
    "axes_of",
    "bounds_of",
    "check_keys",
    "entry_value",
    "kind_of",
    "particles_of",
    "springs_of_selection",
    "target_of",
]


def kind_of(entry: Any, label: str, kinds: Iterable[str]) -> str:
    """The ``kind`` of an entry, one of ``kinds``."""
    kinds = tuple(kinds)
    if not isinstance(entry, dict):
        raise ModelError(f"{label}: must be an object, got {_shown(entry)}")
    kind = entry.get("kind")
    if not isinstance(kind, str) or kind not in kinds:
        raise ModelError(
            f"{label}: unknown kind {_shown(kind)}; expected one of "
            + ", ".join(repr(k) for k in kinds)
        )
    return kind


def check_keys(entry: dict, allowed: set[str], label: str) -> None:
    """Refuse keys an entry of this kind does not take (a typo would be ignored otherwise)."""
    for key in entry:
        if key not in allowed:
            raise ModelError(
                f"{label}: unknown key {_shown(key)}; it takes "
                + ", ".join(repr(k) for k in sorted(allowed))
            )


def _indices(value: Any, count: int, what: str, label: str) -> np.ndarray:
    if not isinstance(value, list):
        raise ModelError(
            f'{label}: {what}s must be a list of indices, "all"'
            + (', "free"' if what == "particle" else "")
            + f' or {{"group": NAME}}, got {_shown(value)}'
        )
    out = []
    for v in value:
        if isinstance(v, bool) or not is_number(v) or v != int(v):
            raise ModelError(f"{label}: {what} index must be an integer, got {_shown(v)}")
        i = int(v)
        if not 0 <= i < count:
            raise ModelError(f"{label}: {what} {i} is out of range (the model has {count} {what}s)")
        out.append(i)
    index = np.array(out, np.int64)
    if len(np.unique(index)) != len(index):
        uniq, counts = np.unique(index, return_counts=True)
        raise ModelError(f"{label}: {what} {int(uniq[np.argmax(counts > 1)])} is listed twice")
    if not len(index):
        raise ModelError(f"{label}: the selection is empty")
    return index


def _group(value: Any, model: Model, label: str) -> np.ndarray:
    if set(value) != {"group"} or not isinstance(value["group"], str):
        raise ModelError(f'{label}: a group selection is {{"group": NAME}}, got {_shown(value)}')
    springs = np.flatnonzero(model.springs_groups == value["group"])
    if not len(springs):
        raise ModelError(f"{label}: no spring is in group {value['group']!r}")
    return springs


def springs_of_selection(entry: dict, model: Model, label: str) -> np.ndarray:
    """The springs an entry selects (``"springs"``, or ``"group"`` as a shorthand)."""
    if "group" in entry:
        if "springs" in entry:
            raise ModelError(f"{label}: give 'springs' or 'group', not both")
        return _group({"group": entry["group"]}, model, label)
    value = entry.get("springs", "all")
    if value == "all":
        if not model.n_springs:
            raise ModelError(f"{label}: the model has no springs")
        return np.arange(model.n_springs)
    if isinstance(value, dict):
        return _group(value, model, label)
    return _indices(value, model.n_springs, "spring", label)


def particles_of(entry: dict, model: Model, label: str, default: Any = "free") -> np.ndarray:
    """The particles an entry selects (``"particles"``)."""
    value = entry.get("particles", default)
    if value == "all":
        return np.arange(model.n_particles)
    if value == "free":
        free = np.flatnonzero(~model.fixed.all(axis=1))  # a planar model's y is held
        if not len(free):
            raise ModelError(f"{label}: the model has no free particles")
        return free
    if isinstance(value, dict):
        springs = _group(value, model, label)
        return np.unique(model.springs_ends[springs])
    return _indices(value, model.n_particles, "particle", label)


def axes_of(entry: dict, label: str) -> np.ndarray:
    """The axes an entry names (``"axes"``: a string of x, y, z; default all three)."""
    value = entry.get("axes", "xyz")
    if isinstance(value, list) and all(isinstance(a, str) for a in value):
        value = "".join(value)
    if (
        not isinstance(value, str)
        or not value
        or any(a not in "xyz" for a in value)
        or len(set(value)) != len(value)
    ):
        raise ModelError(
            f'{label}: \'axes\' must name distinct axes among x, y, z (as "z" or "xy"), '
            f"got {_shown(value)}"
        )
    return np.array(sorted("xyz".index(a) for a in value), np.int64)


def bounds_of(entry: dict, label: str, need_one: bool = False) -> tuple[float, float]:
    """``min`` and ``max`` (−inf / +inf when absent); min ≤ max."""
    out = []
    for key, default in (("min", -math.inf), ("max", math.inf)):
        if key not in entry or entry[key] is None:
            out.append(default)
            continue
        v = entry[key]
        if isinstance(v, bool) or not is_number(v) or not math.isfinite(v):
            raise ModelError(f"{label}: {key!r} must be a finite number, got {_shown(v)}")
        out.append(float(v))
    if need_one and not (math.isfinite(out[0]) or math.isfinite(out[1])):
        raise ModelError(f"{label}: give 'min', 'max' or both")
    if out[0] > out[1]:
        raise ModelError(f"{label}: min {_num(out[0])} > max {_num(out[1])}")
    return out[0], out[1]


def target_of(value: Any, shape: tuple[int, int], label: str) -> np.ndarray:
    """A target as a (k, a) array: a number, a list of k numbers (a = 1) or k rows of a."""
    k, a = shape
    if isinstance(value, bool):
        raise ModelError(f"{label}: target must be numbers, got {_shown(value)}")
    if is_number(value):
        if not math.isfinite(value):
            raise ModelError(f"{label}: target must be finite, got {_shown(value)}")
        return np.full(shape, float(value))
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ModelError(f"{label}: target must be numbers, got {_shown(value)}") from None
    if _has_bool(value):
        raise ModelError(f"{label}: target must be numbers, got {_shown(value)}")
    if array.shape == (k,) and a == 1:
        array = array[:, None]
    if array.shape != shape:
        wanted = f"({k}, {a})" + (f" or ({k},)" if a == 1 else "")
        raise ModelError(
            f"{label}: target must be a number or have shape {wanted}, got {array.shape}"
        )
    if not np.all(np.isfinite(array)):
        raise ModelError(f"{label}: target must be finite numbers")
    return array


def _has_bool(value: Any) -> bool:
    if isinstance(value, bool):
        return True
    if isinstance(value, list):
        return any(_has_bool(v) for v in value)
    return False


def _num(v: float) -> str:
    return f"{v:g}"


def _shown(value: Any) -> str:
    """A short, safe rendering of a value from a file (repr, cut)."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def entry_value(value: Any) -> Any:
    """A value given in Python as a goals file holds it (arrays and tuples as lists)."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [entry_value(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


@dataclass(frozen=True, kw_only=True, eq=False)
class Item:
    """An entry of a goals file as an object: a goal, a parameter or a constraint.

    A subclass sets :attr:`kind` (the file's name for it), :attr:`family` and
    :attr:`keys` (the entry keys it takes, its fields of the same names). Built in
    Python it holds what was given; *bound* to a model (its ``bind``) it is a copy
    checked against the model, holding the arrays it reads.
    """

    kind: ClassVar[str] = ""
    family: ClassVar[str] = ""
    keys: ClassVar[frozenset[str]] = frozenset()
    _bound: Any = field(default=None, init=False, repr=False)

    @classmethod
    def spec(cls, entry: dict) -> Item:
        """The unbound object of a goals-file ``entry``, its values as they stand (unchecked)."""
        names = {f.name for f in fields(cls) if f.init}
        return cls(**{k: v for k, v in entry.items() if k in names})

    def _given(self, extra: tuple[str, ...] = ()) -> dict[str, Any]:
        """``kind`` and the fields named by :attr:`keys` and ``extra`` that are not None."""
        out: dict[str, Any] = {"kind": self.kind}
        names = [f.name for f in fields(self) if f.name in self.keys] + list(extra)
        for name in names:
            if getattr(self, name) is not None:
                out[name] = entry_value(getattr(self, name))
        return out

    def _need(self) -> Any:
        if self._bound is None:
            raise ModelError(
                f"{type(self).__name__}: bind the {self.family} to a model first "
                f"({self.family}.bind(model))"
            )
        return self._bound

    @property
    def bound(self) -> bool:
        """Whether it was checked against a model (``bind``)."""
        return self._bound is not None

    @property
    def number(self) -> int:
        """Its place in its list (for messages and reports)."""
        return self._need().number

    @property
    def index(self) -> np.ndarray:
        """(k,) int: the springs or particles of its items."""
        return self._need().index

    @property
    def label(self) -> str:
        return f"{self.family} {self.number} ({self.kind})"


class Slots(NamedTuple):
    """What binding gives a parameter or constraint: its items and bounds."""

    number: int
    index: np.ndarray
    axis: np.ndarray
    lower: float
    upper: float


@dataclass(frozen=True, kw_only=True, eq=False)
class BoundedItem(Item, ABC):
    """An item with bounds ``min`` and ``max`` on the model values it selects."""

    min: Any = None
    max: Any = None

    def entry(self) -> dict[str, Any]:
        """This object as a ``funicular-goals`` entry (fields left at None left out)."""
        return self._given(("min", "max"))

    def bind(self, model: Model, number: int = 1) -> BoundedItem:
        """This object checked against ``model``: a copy holding its items and bounds."""
        return type(self).from_entry(number, self.entry(), model)

    @classmethod
    @abstractmethod
    def from_entry(cls, number: int, entry: dict, model: Model) -> BoundedItem:
        """A bound object of this class from a goals-file ``entry`` (its kind read)."""

    @property
    def axis(self) -> np.ndarray:
        """(k,) int: the axis of each particle item (0 for springs)."""
        return self._need().axis

    @property
    def lower(self) -> float:
        """Lower bound (−inf when none)."""
        return self._need().lower

    @property
    def upper(self) -> float:
        """Upper bound (+inf when none)."""
        return self._need().upper
