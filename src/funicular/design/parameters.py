"""Design parameters: which model values the optimiser may change, and their bounds.

A parameter entry of a goals file names a kind and a selection::

    {"kind": "rest_length", "springs": "all", "min": 0.5, "max": 2.0}
    {"kind": "force_density", "springs": [0, 1, 2], "min": -20.0, "max": -0.01}
    {"kind": "stiffness", "group": "ribs", "min": 1e3, "max": 1e5, "shared": true}
    {"kind": "support", "particles": [0, 12], "axes": "z", "min": -1.0, "max": 1.0}
    {"kind": "load", "particles": "free", "axes": "z", "min": -5.0, "max": 0.0}

Each selected spring (or particle axis) is one *slot*; a shared entry ties all its
slots to one value. The optimiser sees only the flat vector ``p`` of the entries'
values, in file order; :class:`Parameters` maps it onto the model's arrays
(:class:`Values`) and pulls gradients with respect to the slots back onto ``p``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from ..errors import ModelError
from ..model import Model
from .selection import axes_of, bounds_of, check_keys, kind_of, particles_of, springs_of_selection

__all__ = ["PARAMETER_KINDS", "Parameter", "Parameters", "Values", "values_of", "model_with"]

PARAMETER_KINDS = ("rest_length", "force_density", "stiffness", "support", "load")
_SPRING_KINDS = ("rest_length", "force_density", "stiffness")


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
    new = model.copy()
    new.springs_rest_lengths = values.rest.copy()
    new.springs_stiffness = values.stiffness.copy()
    new.springs_EA = values.ea.copy()
    new.springs_force_density = values.q.copy()
    x = values.positions
    if positions is not None:
        x = np.where(model.fixed, values.positions, positions)
    new.positions = np.array(x, dtype=float, copy=True)
    new.loads = values.loads.copy()
    return new


@dataclass(frozen=True)
class Parameter:
    """One parameter entry: its kind, slots and bounds.

    Attributes
    ----------
    number : int
        Position of the entry in the goals file (for messages).
    kind : str
    index : (k,) int
        The springs (spring kinds) or particles (support, load) of the slots.
    axis : (k,) int
        The axis of each slot (support, load); 0 for spring kinds.
    shared : bool
        One value for every slot.
    lower, upper : float
        Bounds (−inf / +inf when not given).
    """

    number: int
    kind: str
    index: np.ndarray
    axis: np.ndarray
    shared: bool
    lower: float
    upper: float

    @property
    def size(self) -> int:
        """Number of entries of ``p`` this parameter holds."""
        return 1 if self.shared else len(self.index)

    @property
    def label(self) -> str:
        return f"parameter {self.number} ({self.kind})"


class Parameters:
    """All parameter entries of a design, and the map between ``p`` and the model values."""

    def __init__(self, entries: list[Parameter], model: Model) -> None:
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
            current = self._read(base, e)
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
        rest, stiffness, ea = base.rest.copy(), base.stiffness.copy(), base.ea.copy()
        q, positions, loads = base.q.copy(), base.positions.copy(), base.loads.copy()
        for e, owner in zip(self.entries, self._owner, strict=True):
            v = p[owner]
            if e.kind == "rest_length":
                rest[e.index] = v
            elif e.kind == "force_density":
                q[e.index] = v
            elif e.kind == "stiffness":
                stiffness[e.index] = v
                ea[e.index] = np.nan
            elif e.kind == "support":
                positions[e.index, e.axis] = v
            else:
                loads[e.index, e.axis] = v
        return Values(rest, stiffness, ea, q, positions, loads)

    def written(self, model: Model, values: Values) -> Values:
        """``values`` as the model file stores them: a stiffness on an EA spring as EA = k·L."""
        on_ea = ~np.isnan(model.springs_EA) & np.isnan(values.ea)
        ea = np.where(on_ea, values.stiffness * values.rest, values.ea)
        stiffness = np.where(on_ea, np.nan, values.stiffness)
        return values._replace(stiffness=stiffness, ea=ea)

    def pull(self, slot_gradients: dict[str, np.ndarray]) -> np.ndarray:
        """Gradient on ``p`` from gradients on the model values.

        ``slot_gradients`` maps ``"rest_length"``, ``"force_density"``,
        ``"stiffness"`` to (..., m) arrays and ``"support"``, ``"load"`` to
        (..., n, 3) arrays; a leading batch shape is kept.
        """
        key, first = next(iter(slot_gradients.items()))
        lead = first.shape[:-1] if key in _SPRING_KINDS else first.shape[:-2]
        out = np.zeros(lead + (self.size,))
        for e, owner in zip(self.entries, self._owner, strict=True):
            g = slot_gradients[e.kind]
            part = g[..., e.index] if e.kind in _SPRING_KINDS else g[..., e.index, e.axis]
            if e.shared:
                out[..., owner[0]] = part.sum(axis=-1)
            else:
                out[..., owner] = part
        return out

    def push(self, v: np.ndarray) -> dict[str, np.ndarray]:
        """Changes of the model values for a change ``v`` of ``p``: the transpose of :meth:`pull`.

        Returns ``kind -> (m,)`` for spring kinds and ``kind -> (n, 3)`` for support and
        load, for the kinds present (zero on slots no entry names).
        """
        v = np.asarray(v, float)
        out: dict[str, np.ndarray] = {}
        for e, owner in zip(self.entries, self._owner, strict=True):
            if e.kind not in out:
                shape = (self.n_springs,) if e.kind in _SPRING_KINDS else (self.n_particles, 3)
                out[e.kind] = np.zeros(shape)
            if e.kind in _SPRING_KINDS:  # no slot is named twice (parse_parameters)
                out[e.kind][e.index] += v[owner]
            else:
                out[e.kind][e.index, e.axis] += v[owner]
        return out

    def kinds(self) -> set[str]:
        """The parameter kinds present (the adjoint computes only those)."""
        return {e.kind for e in self.entries}

    def table(self, p: np.ndarray) -> list[dict[str, Any]]:
        """Per entry: its kind, selection and values (for reports and result files)."""
        out = []
        for e, owner in zip(self.entries, self._owner, strict=True):
            item: dict[str, Any] = {"kind": e.kind}
            key = "springs" if e.kind in _SPRING_KINDS else "particles"
            item[key] = e.index.tolist()
            if e.kind in ("support", "load"):
                item["axes"] = ["xyz"[a] for a in e.axis.tolist()]
            item["values"] = p[owner[:1]].tolist() if e.shared else p[owner].tolist()
            if e.shared:
                item["shared"] = True
            lo, hi = e.lower, e.upper
            at = np.zeros(len(owner), bool)
            scale = np.maximum(1.0, np.abs(p[owner]))
            if np.isfinite(lo):
                at |= p[owner] <= lo + 1e-9 * scale
            if np.isfinite(hi):
                at |= p[owner] >= hi - 1e-9 * scale
            item["at_bounds"] = int(at[:1].sum() if e.shared else at.sum())
            out.append(item)
        return out

    @staticmethod
    def _read(values: Values, e: Parameter) -> np.ndarray:
        if e.kind == "rest_length":
            return values.rest[e.index]
        if e.kind == "force_density":
            return values.q[e.index]
        if e.kind == "stiffness":
            return values.k[e.index]
        if e.kind == "support":
            return values.positions[e.index, e.axis]
        return values.loads[e.index, e.axis]


def parse_parameter(number: int, entry: Any, model: Model) -> Parameter:
    """One parameter entry of a goals file, checked against ``model``."""
    kind = kind_of(entry, f"parameter {number}", PARAMETER_KINDS)
    label = f"parameter {number} ({kind})"
    common = {"kind", "min", "max", "shared"}
    if kind in _SPRING_KINDS:
        check_keys(entry, common | {"springs", "group"}, label)
        springs = springs_of_selection(entry, model, label)
        fd = model.springs_is_force_density[springs]
        if kind == "force_density" and not fd.all():
            s = int(springs[np.argmin(fd)])
            raise ModelError(
                f"{label}: spring {s} is not a force-density spring (the model gives it "
                "a stiffness or EA; a force-density parameter needs 'force_density' there)"
            )
        if kind != "force_density" and fd.any():
            s = int(springs[np.argmax(fd)])
            raise ModelError(
                f"{label}: spring {s} is a force-density spring (it has no "
                f"{'rest length' if kind == 'rest_length' else 'stiffness'}; use "
                "'force_density')"
            )
        index, axis = springs, np.zeros(len(springs), np.int64)
    else:
        check_keys(entry, common | {"particles", "axes"}, label)
        particles = particles_of(entry, model, label)
        axes = axes_of(entry, label)
        index = np.repeat(particles, len(axes))
        axis = np.tile(axes, len(particles))
        if kind == "support":
            held = model.fixed[index, axis]
            if not held.all():
                bad = int(np.argmin(held))
                raise ModelError(
                    f"{label}: particle {int(index[bad])} is not restrained along "
                    f"{'xyz'[int(axis[bad])]} (a support parameter moves a restrained coordinate)"
                )
    lower, upper = bounds_of(entry, label)
    if kind in ("rest_length", "stiffness"):
        if upper <= 0:
            raise ModelError(f"{label}: max must be > 0 (a {kind.replace('_', ' ')} is positive)")
        if not np.isfinite(lower) or lower <= 0:
            current = values_of(model)
            now = current.rest[index] if kind == "rest_length" else current.k[index]
            floor = 1e-6 * float(np.min(now, initial=np.inf)) if len(now) else 1e-12
            lower = max(lower, floor) if np.isfinite(lower) else floor
    shared = entry.get("shared", False)
    if not isinstance(shared, bool):
        raise ModelError(f"{label}: 'shared' must be true or false, got {shared!r}")
    return Parameter(number, kind, index, axis, shared, float(lower), float(upper))


def parse_parameters(entries: Any, model: Model) -> Parameters:
    """The ``parameters`` list of a goals file; no slot may be named twice."""
    if not isinstance(entries, list):
        raise ModelError(f"'parameters' must be a list, got {type(entries).__name__}")
    if not entries:
        raise ModelError("'parameters' is empty: name at least one value the optimiser may change")
    parsed = [parse_parameter(i, e, model) for i, e in enumerate(entries)]
    seen: dict[tuple, int] = {}
    for e in parsed:
        family = "spring" if e.kind in _SPRING_KINDS else "particle"
        for i, a in zip(e.index.tolist(), e.axis.tolist(), strict=True):
            key = (e.kind, i, a)
            if key in seen:
                where = f"{family} {i}" + (f" along {'xyz'[a]}" if family == "particle" else "")
                first = seen[key]
                raise ModelError(
                    f"{e.label}: {where} is already a parameter"
                    + (f" of parameter {first}" if first != e.number else " (listed twice)")
                )
            seen[key] = e.number
    return Parameters(parsed, model)
