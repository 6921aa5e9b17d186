"""The model: what the designer draws.

Particles, springs and loads held as flat numpy arrays (structure of arrays),
with a small builder API on top and the JSON model file.

Examples
--------
Two supports and one hanging mass:

>>> from funicular import Model, solve
>>> m = Model(name="one mass")
>>> a = m.add_particle([0, 0, 0], mass=0.0, fixed=True)
>>> b = m.add_particle([1, 0, 0], mass=2.0)
>>> c = m.add_particle([2, 0, 0], mass=0.0, fixed=True)
>>> m.add_spring(a, b, stiffness=1e4)
0
>>> m.add_spring(b, c, stiffness=1e4)
1
>>> r = solve(m)
>>> bool(r.converged), round(float(r.reactions[[a, c], 2].sum()), 6)
(True, 19.62)
"""

from __future__ import annotations

import copy
import json
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._validate import BEHAVIORS
from ._validate import array as _array
from ._validate import axes_mask as _axes_mask
from ._validate import behaviors as _behaviors
from ._validate import block as _block
from ._validate import column as _column
from ._validate import index as _index_value
from ._validate import is_number as _is_number
from ._validate import number as _number_value
from ._validate import text as _text
from ._validate import vec3 as _vec3_value
from .errors import ModelError
from .io.atomic import atomic_output, atomic_paths, write_json_atomic, write_text_atomic

__all__ = [
    "BEHAVIORS",
    "ELASTIC",
    "TENSION_ONLY",
    "COMPRESSION_ONLY",
    "DEFAULT_UNITS",
    "SPRING_ARRAYS",
    "LARGEST",
    "Model",
    "check_positions",
    "write_json_atomic",
    "write_text_atomic",
    "atomic_output",
    "atomic_paths",
]

ELASTIC, TENSION_ONLY, COMPRESSION_ONLY = 0, 1, 2
DEFAULT_UNITS = {"length": "m", "force": "kN", "mass": "t"}
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
MODEL_FORMAT, MODEL_VERSION = "funicular-model", 1
#: The per-spring arrays of a :class:`Model`, each of length m (what an edit that keeps,
#: drops or appends springs must carry along).
SPRING_ARRAYS = (
    "springs_ends",
    "springs_stiffness",
    "springs_EA",
    "springs_force_density",
    "springs_rest_lengths",
    "springs_damping",
    "springs_behavior",
    "springs_groups",
)

#: The largest magnitude a coordinate difference, force or stiffness may have: the
#: solver squares lengths and forces (norms, energies), and the square of anything
#: larger overflows to infinity.
LARGEST = float(np.sqrt(np.finfo(float).max))


def _norms(vectors: np.ndarray) -> np.ndarray:
    """Row norms (k, 3) that overflow only when the norm itself is beyond the float range."""
    peak = np.abs(vectors).max(axis=1, initial=0.0)
    safe = np.where(peak > 0, peak, 1.0)
    with np.errstate(over="ignore", invalid="ignore"):
        return peak * np.sqrt(
            np.einsum("ij,ij->i", vectors / safe[:, None], vectors / safe[:, None])
        )


def _too_large(what: str, value: float, detail: str) -> ModelError:
    size = "overflows" if not np.isfinite(value) else f"= {value:.6g} is too large"
    return ModelError(
        f"{what} {size} ({detail}): the solver squares it, and beyond {LARGEST:.3g} that overflows"
    )


def _add_load(loads: np.ndarray, i: int, force: np.ndarray, what: str) -> None:
    """``loads[i] += force``, refusing a sum beyond the float range."""
    with np.errstate(over="ignore", invalid="ignore"):
        total = loads[i] + force
    if not np.isfinite(total).all():
        raise ModelError(f"{what}: the loads on particle {i} add up to more than the float range")
    loads[i] = total


def _check_texts(model: Model) -> None:
    """The name, units and group names are text every file format can hold."""
    _text(model.name, "'name'")
    if not isinstance(model.units, dict):
        raise ModelError(f"'units' must map quantity names to unit names, got {model.units!r}")
    for key, value in model.units.items():
        _text(key, "'units'")
        _text(value, f"'units' {key!r}")
    groups = model.springs_groups
    if len(groups) and not all(type(g) is str and g.isascii() for g in groups):
        for s, g in enumerate(groups):
            _text(g, f"spring {s}: 'group'")


def check_positions(model: Model, positions: np.ndarray, what: str) -> np.ndarray:
    """``positions (n, 3)`` as a form of ``model`` the analysis can compute with.

    They must be finite, and the form's extent, its spring lengths and forces
    k·l must stay below :data:`LARGEST` (a result file, an export of any form).
    Raise :class:`ModelError` starting with ``what``; return the positions (float).
    """
    x = _array(positions, float, what)
    if x.shape != (model.n_particles, 3):
        raise ModelError(f"{what} must have shape ({model.n_particles}, 3), got {x.shape}")
    if not np.isfinite(x).all():
        raise ModelError(f"{what} must be finite numbers")
    form = copy.copy(model)
    form.positions = x
    try:
        _check_extent(x, "the form's extent")
        _check_spring_scales(form, slice(None), 0)
    except ModelError as exc:
        raise ModelError(f"{what}: {exc}") from None
    return x


def _check_extent(x: np.ndarray, what: str) -> None:
    if len(x):
        with np.errstate(over="ignore", invalid="ignore"):
            low, high = x.min(axis=0), x.max(axis=0)
            extent = high - low
        a = int(np.argmax(extent))
        if not extent[a] <= LARGEST:
            raise _too_large(
                what, float(extent[a]), f"{'xyz'[a]} from {low[a]:.6g} to {high[a]:.6g}"
            )


def _check_magnitudes(model: Model) -> None:
    """What the solver computes with stays finite: extent, weights, loads, gravity."""
    _check_extent(model.positions, "the model's extent")
    g = float(_norms(model.gravity[None, :])[0])
    if not g <= LARGEST:
        raise _too_large("gravity |g|", g, f"g = {model.gravity.tolist()}")
    with np.errstate(over="ignore"):
        weights = model.masses * g
    _refuse_large(
        weights,
        lambda i: f"particle {i}: its weight m·|g|",
        lambda i: f"mass {model.masses[i]:.6g}, |g| {g:.6g}",
    )
    _refuse_large(
        _norms(model.loads),
        lambda i: f"particle {i}: its point load",
        lambda i: f"{model.loads[i].tolist()}",
    )


def _check_spring_scales(model: Model, sl: slice, offset: int) -> None:
    """Each spring's drawn length, stiffness and force scale k·L stay finite."""
    ends = model.springs_ends[sl]
    if not len(ends):
        return
    with np.errstate(over="ignore", invalid="ignore"):
        lengths = _norms(model.positions[ends[:, 1]] - model.positions[ends[:, 0]])
        k = model.springs_k[sl]
        rest = model.springs_rest_lengths[sl]
        scale = np.abs(k) * np.maximum(rest, lengths)

    def particles(s: int) -> str:
        return f"particles {int(ends[s, 0])} and {int(ends[s, 1])}"

    _refuse_large(lengths, lambda s: f"spring {s + offset}: its drawn length", particles)
    _refuse_large(np.abs(k), lambda s: f"spring {s + offset}: its stiffness", particles)
    _refuse_large(
        scale,
        lambda s: f"spring {s + offset}: its force scale k·L",
        lambda s: f"k {k[s]:.6g}, length {max(rest[s], lengths[s]):.6g}",
    )


def _refuse_large(
    values: np.ndarray, what: Callable[[int], str], detail: Callable[[int], str]
) -> None:
    """Raise for the first of ``values`` over :data:`LARGEST` (or not a number)."""
    bad = ~(values <= LARGEST)
    if bad.any():
        i = int(np.argmax(bad))
        raise _too_large(what(i), float(values[i]), detail(i))


def _force_density_exclusive(s: int, given: dict[str, Any]) -> None:
    """Raise naming the first of ``given`` (stiffness, EA, rest_length) that is not None."""
    for key, value in given.items():
        if value is not None:
            raise ModelError(
                f"spring {s}: 'force_density' is exclusive with {key!r} "
                f"(a force-density spring has force q·l and no rest length), got {key}={value!r}"
            )


class Model:
    """A particle-spring model (structure of arrays).

    Parameters are keyword-only arrays; every one may be omitted to start empty.

    Parameters
    ----------
    positions : (n, 3) float
        Particle coordinates.
    masses : (n,) float, optional
        Lumped masses (default 1.0). Gravity acts on them.
    fixed : (n, 3) bool, optional
        Support restraint per axis (default free).
    loads : (n, 3) float, optional
        Point loads per particle (default zero), added to the weights.
    springs_ends : (m, 2) int
        Particle indices joined by each spring.
    springs_stiffness : (m,) float, optional
        Stiffness k (force per unit extension); NaN where ``springs_EA`` gives it.
    springs_EA : (m,) float, optional
        Axial rigidity EA, so that k = EA / rest length; NaN where k is given.
    springs_force_density : (m,) float, optional
        Force density q (force per unit length, q > 0 tension, q < 0 compression) of a
        force-density spring, whose axial force is q·l: a spring of zero rest length and
        stiffness q. NaN for an ordinary spring (given by k or EA). Exclusive with
        ``springs_stiffness``, ``springs_EA`` and a rest length (0 or NaN there).
    springs_rest_lengths : (m,) float, optional
        Rest lengths; NaN (or omitted) means the initial distance (0 for a
        force-density spring).
    springs_damping : (m,) float, optional
        Damping coefficient along the spring (force per unit relative speed).
    springs_behavior : (m,) int or str, optional
        0 ``elastic``, 1 ``tension_only`` (a cable), 2 ``compression_only`` (a strut).
    springs_groups : (m,) str, optional
        Group names (for edits such as "scale the rest lengths of group ribs").
    gravity : (3,) float
        Gravitational acceleration acting on the masses (default (0, 0, -9.81)).
    faces : list of index tuples, optional
        Faces of a net (quads, triangles), used by views and exports only.
    name : str
    units : dict
        The units the user chose (``length``, ``force``, ``mass``); recorded, never converted.
    validate : bool
        Check the model at once (default True).
    """

    def __init__(
        self,
        *,
        positions: Any = None,
        masses: Any = None,
        fixed: Any = None,
        loads: Any = None,
        springs_ends: Any = None,
        springs_stiffness: Any = None,
        springs_EA: Any = None,
        springs_force_density: Any = None,
        springs_rest_lengths: Any = None,
        springs_damping: Any = None,
        springs_behavior: Any = None,
        springs_groups: Any = None,
        gravity: Any = DEFAULT_GRAVITY,
        faces: Iterable[Sequence[int]] | None = None,
        name: str = "",
        units: dict[str, str] | None = None,
        validate: bool = True,
    ) -> None:
        pos = np.zeros((0, 3)) if positions is None else _array(positions, float, "positions")
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ModelError(f"positions must have shape (n, 3), got {pos.shape}")
        n = len(pos)
        self.positions = pos
        self.masses = _column(masses, n, 1.0, float, "masses")
        self.fixed = _block(fixed, n, bool, "fixed")
        self.loads = _block(loads, n, float, "loads")
        ends = np.zeros((0, 2), np.int64)
        if springs_ends is not None:
            ends = np.asarray(springs_ends)
            if not np.issubdtype(ends.dtype, np.integer):
                ends = _array(springs_ends, float, "springs_ends")
        if ends.size == 0:
            ends = np.zeros((0, 2), np.int64)
        if ends.ndim != 2 or ends.shape[1] != 2:
            raise ModelError(f"springs_ends must have shape (m, 2), got {ends.shape}")
        if not np.issubdtype(ends.dtype, np.integer):
            whole = np.isfinite(ends) & (ends == np.round(ends)) & (np.abs(ends) < 2.0**62)
            if not whole.all():
                raise ModelError("springs_ends must hold integer particle indices")
        self.springs_ends = ends.astype(np.int64)
        m = len(self.springs_ends)
        k = _column(springs_stiffness, m, np.nan, float, "springs_stiffness")
        ea = _column(springs_EA, m, np.nan, float, "springs_EA")
        q = _column(springs_force_density, m, np.nan, float, "springs_force_density")
        if springs_stiffness is None and springs_EA is None and springs_force_density is None and m:
            raise ModelError(
                "give springs_stiffness, springs_EA or springs_force_density for the springs"
            )
        self.springs_stiffness = k
        self.springs_EA = ea
        self.springs_force_density = q
        self.springs_rest_lengths = _column(
            springs_rest_lengths, m, np.nan, float, "springs_rest_lengths"
        )
        self.springs_damping = _column(springs_damping, m, 0.0, float, "springs_damping")
        self.springs_behavior = _behaviors(springs_behavior, m)
        if springs_groups is None:
            self.springs_groups = np.full(m, "", dtype=object)
        else:
            self.springs_groups = np.array([str(g) for g in springs_groups], dtype=object)
            if len(self.springs_groups) != m:
                raise ModelError(f"springs_groups must have length {m}")
        g = _array(gravity, float, "gravity")
        if g.shape != (3,):
            raise ModelError(f"gravity must be 3 numbers, got {gravity!r}")
        self.gravity = g
        self.faces: list[tuple[int, ...]] = [tuple(int(i) for i in f) for f in (faces or [])]
        self.name = str(name)
        self.units = dict(DEFAULT_UNITS if units is None else units)
        self._fill_rest_lengths()
        if validate:
            self.validate()

    # ------------------------------------------------------------------ sizes
    @property
    def n_particles(self) -> int:
        """Number of particles n."""
        return len(self.positions)

    @property
    def n_springs(self) -> int:
        """Number of springs m."""
        return len(self.springs_ends)

    @property
    def springs_k(self) -> np.ndarray:
        """(m,) effective stiffness: k, EA / rest length where EA was given, q where q was."""
        ea, q = self.springs_EA, self.springs_force_density
        with np.errstate(divide="ignore", invalid="ignore"):
            k = np.where(np.isnan(ea), self.springs_stiffness, ea / self.springs_rest_lengths)
        return np.where(np.isnan(q), k, q)

    @property
    def springs_is_force_density(self) -> np.ndarray:
        """(m,) bool: True for the springs given by a force density (force q·l)."""
        return ~np.isnan(self.springs_force_density)

    @property
    def is_force_density(self) -> bool:
        """True when the model has springs and every one is a force-density spring.

        Such a model is linear: its equilibrium solves one q-weighted Laplacian.
        """
        return self.n_springs > 0 and bool(self.springs_is_force_density.all())

    @property
    def external_forces(self) -> np.ndarray:
        """(n, 3) weight m·g plus point loads on every particle."""
        return self.masses[:, None] * self.gravity[None, :] + self.loads

    def __repr__(self) -> str:
        label = f" {self.name!r}" if self.name else ""
        return (
            f"<Model{label}: {self.n_particles} particles, {self.n_springs} springs, "
            f"{int(self.fixed.any(axis=1).sum())} supports>"
        )

    # ---------------------------------------------------------------- builder
    def add_particle(
        self,
        position: Sequence[float],
        *,
        mass: float = 1.0,
        fixed: bool | str | Sequence[bool] = False,
        load: Sequence[float] | None = None,
    ) -> int:
        """Append a particle and return its index."""
        i = self.n_particles
        p = _vec3_value(position, f"particle {i}: position")
        mass_value = _number_value(mass, f"particle {i}: mass")
        if not mass_value >= 0:
            raise ModelError(f"particle {i}: mass must be a finite number >= 0, got {mass!r}")
        self.positions = np.vstack([self.positions, p[None, :]])
        self.masses = np.append(self.masses, mass_value)
        self.fixed = np.vstack([self.fixed, _axes_mask(fixed, f"particle {i}")[None, :]])
        self.loads = np.vstack([self.loads, np.zeros((1, 3))])
        if load is not None:
            self.load(i, load)
        return i

    def add_spring(
        self,
        i: int,
        j: int,
        *,
        stiffness: float | None = None,
        EA: float | None = None,
        rest_length: float | None = None,
        force_density: float | None = None,
        damping: float = 0.0,
        behavior: str | int = "elastic",
        group: str = "",
    ) -> int:
        """Append a spring from particle ``i`` to ``j`` and return its index.

        Give exactly one of ``stiffness`` (k, force per unit extension), ``EA``
        (axial rigidity, k = EA / rest length) and ``force_density`` (q: axial force
        q·l, tension for q > 0, compression for q < 0; no rest length, elastic).
        ``rest_length`` defaults to the current distance between the particles.
        """
        s = self.n_springs
        if force_density is not None:
            _force_density_exclusive(
                s, {"stiffness": stiffness, "EA": EA, "rest_length": rest_length}
            )
        elif (stiffness is None) == (EA is None):
            which = "neither" if stiffness is None else "both"
            raise ModelError(f"spring {s}: give exactly one of 'stiffness' and 'EA', got {which}")
        if isinstance(behavior, (int, np.integer)) and not isinstance(behavior, bool):
            if not 0 <= int(behavior) < len(BEHAVIORS):
                raise ModelError(f"spring {s}: unknown behavior code {behavior!r}")
            behavior = BEHAVIORS[int(behavior)]
        if behavior not in BEHAVIORS:
            raise ModelError(
                f"spring {s}: unknown behavior {behavior!r}; expected one of "
                + ", ".join(repr(b) for b in BEHAVIORS)
            )
        ends = np.array(
            [[_index_value(i, f"spring {s}: end"), _index_value(j, f"spring {s}: end")]]
        )
        candidate = self.copy()
        candidate.springs_ends = np.vstack([self.springs_ends, ends])
        candidate.springs_stiffness = np.append(
            self.springs_stiffness,
            np.nan if stiffness is None else _number_value(stiffness, f"spring {s}: stiffness"),
        )
        candidate.springs_EA = np.append(
            self.springs_EA, np.nan if EA is None else _number_value(EA, f"spring {s}: EA")
        )
        candidate.springs_force_density = np.append(
            self.springs_force_density,
            np.nan
            if force_density is None
            else _number_value(force_density, f"spring {s}: force density"),
        )
        candidate.springs_rest_lengths = np.append(
            self.springs_rest_lengths,
            np.nan
            if rest_length is None
            else _number_value(rest_length, f"spring {s}: rest length"),
        )
        candidate.springs_damping = np.append(
            self.springs_damping, _number_value(damping, f"spring {s}: damping")
        )
        candidate.springs_behavior = np.append(
            self.springs_behavior, np.int8(BEHAVIORS.index(behavior))
        )
        candidate.springs_groups = np.append(
            self.springs_groups, np.array([_text(group, f"spring {s}: 'group'")], object)
        )
        candidate._fill_rest_lengths()
        candidate._validate_springs(only=slice(s, s + 1))
        self.__dict__.update(candidate.__dict__)
        return s

    def fix(self, i: int, axes: bool | str | Sequence[bool] = True) -> None:
        """Restrain particle ``i`` on ``axes`` (``True`` = all, ``"xz"``, or 3 booleans)."""
        self._check_particle(i)
        self.fixed[i] |= _axes_mask(axes, f"particle {i}")

    def release(self, i: int, axes: bool | str | Sequence[bool] = True) -> None:
        """Free particle ``i`` on ``axes``."""
        self._check_particle(i)
        self.fixed[i] &= ~_axes_mask(axes, f"particle {i}")

    def load(self, i: int, force: Sequence[float]) -> None:
        """Add the point load ``force`` (3 numbers) to particle ``i``."""
        self._check_particle(i)
        _add_load(self.loads, i, _vec3_value(force, f"load on particle {i}: force"), "load")

    def copy(self) -> Model:
        """A deep copy (arrays are copied)."""
        new = Model.__new__(Model)
        for key, value in self.__dict__.items():
            if isinstance(value, np.ndarray):
                new.__dict__[key] = value.copy()
            elif isinstance(value, (list, dict)):
                new.__dict__[key] = type(value)(value)
            else:
                new.__dict__[key] = value
        return new

    def _check_particle(self, i: Any) -> None:
        i = _index_value(i, "particle")
        if not 0 <= i < self.n_particles:
            raise ModelError(
                f"particle {i} does not exist (the model has {self.n_particles} particles)"
            )

    def _fill_rest_lengths(self) -> None:
        rest = self.springs_rest_lengths
        rest[self.springs_is_force_density & np.isnan(rest)] = 0.0
        missing = np.isnan(rest)
        self._rest_defaulted = missing
        if missing.any():
            ends = self.springs_ends[missing]
            n = self.n_particles
            ok = (ends >= 0).all(axis=1) & (ends < n).all(axis=1)
            lengths = np.full(len(ends), np.nan)
            if ok.any():
                e = ends[ok]
                with np.errstate(over="ignore", invalid="ignore"):  # validate() says which
                    lengths[ok] = _norms(self.positions[e[:, 1]] - self.positions[e[:, 0]])
            self.springs_rest_lengths[missing] = lengths

    # ------------------------------------------------------------- validation
    def validate(self) -> None:
        """Raise :class:`ModelError` naming the first offending item, if any."""
        n = self.n_particles
        bad = ~np.isfinite(self.positions).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ModelError(
                f"particle {i}: position must be 3 finite numbers, got {self.positions[i].tolist()}"
            )
        bad = ~(np.isfinite(self.masses) & (self.masses >= 0))
        if bad.any():
            i = int(np.argmax(bad))
            raise ModelError(
                f"particle {i}: mass must be a finite number >= 0, got {self.masses[i]}"
            )
        bad = ~np.isfinite(self.loads).all(axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            raise ModelError(
                f"particle {i}: load must be 3 finite numbers, got {self.loads[i].tolist()}"
            )
        if not np.isfinite(self.gravity).all():
            raise ModelError(f"gravity must be 3 finite numbers, got {self.gravity.tolist()}")
        _check_texts(self)
        _check_magnitudes(self)
        for f, face in enumerate(self.faces):
            if len(face) < 3 or any(not 0 <= v < n for v in face):
                raise ModelError(
                    f"face {f}: needs 3 or more existing particle indices, got {list(face)}"
                )
        self._validate_springs()

    def _validate_springs(self, only: slice | None = None) -> None:
        n = self.n_particles
        sl = slice(None) if only is None else only
        offset = 0 if only is None else (only.start or 0)
        ends = self.springs_ends[sl]

        def first(mask: np.ndarray) -> int:
            return int(np.argmax(mask))

        out = (ends < 0) | (ends >= n)
        if out.any():
            s = first(out.any(axis=1))
            e = int(ends[s][out[s]][0])
            raise ModelError(
                f"spring {s + offset}: end {e} is out of range (the model has {n} particles)"
            )
        same = ends[:, 0] == ends[:, 1]
        if same.any():
            s = first(same)
            raise ModelError(f"spring {s + offset} joins particle {int(ends[s, 0])} to itself")
        k = self.springs_stiffness[sl]
        ea = self.springs_EA[sl]
        q = self.springs_force_density[sl]
        rest = self.springs_rest_lengths[sl]
        by_q = ~np.isnan(q)
        if by_q.any():
            clash = by_q & (~np.isnan(k) | ~np.isnan(ea) | (rest != 0))
            if clash.any():
                s = first(clash)
                _force_density_exclusive(
                    s + offset,
                    {
                        "stiffness": None if np.isnan(k[s]) else float(k[s]),
                        "EA": None if np.isnan(ea[s]) else float(ea[s]),
                        "rest_length": None if rest[s] == 0 else float(rest[s]),
                    },
                )
            bad = by_q & ~(np.isfinite(q) & (q != 0))
            if bad.any():
                s = first(bad)
                raise ModelError(
                    f"spring {s + offset}: force density must be finite and nonzero, got {q[s]}"
                )
            bad = by_q & (self.springs_behavior[sl] != ELASTIC)
            if bad.any():
                s = first(bad)
                raise ModelError(
                    f"spring {s + offset}: a force-density spring is elastic (the sign of q "
                    f"makes it a tie or a strut), got behavior "
                    f"{BEHAVIORS[int(self.springs_behavior[sl][s])]!r}"
                )
        both = ~by_q & ~np.isnan(k) & ~np.isnan(ea)
        neither = ~by_q & np.isnan(k) & np.isnan(ea)
        for mask, word in ((both, "both"), (neither, "neither")):
            if mask.any():
                s = first(mask)
                raise ModelError(
                    f"spring {s + offset}: give exactly one of 'stiffness' and 'EA', got {word}"
                )
        for values, label in ((k, "stiffness"), (ea, "EA")):
            given = ~np.isnan(values)
            bad = given & ~(np.isfinite(values) & (values > 0))
            if bad.any():
                s = first(bad)
                raise ModelError(
                    f"spring {s + offset}: {label} must be finite and > 0, got {values[s]}"
                )
        bad = ~by_q & ~(np.isfinite(rest) & (rest > 0))
        if bad.any():
            s = first(bad)
            defaulted = getattr(self, "_rest_defaulted", None)
            from_distance = defaulted is not None and len(defaulted) == self.n_springs
            from_distance = from_distance and bool(defaulted[s + offset])
            coincide = from_distance and rest[s] == 0
            hint = " (its ends coincide: give rest_length)" if coincide else ""
            raise ModelError(
                f"spring {s + offset}: rest length must be finite and > 0, got {rest[s]}{hint}"
            )
        _check_spring_scales(self, sl, offset)
        damping = self.springs_damping[sl]
        bad = ~(np.isfinite(damping) & (damping >= 0))
        if bad.any():
            s = first(bad)
            raise ModelError(
                f"spring {s + offset}: damping must be finite and >= 0, got {damping[s]}"
            )
        # duplicates: the same unordered pair twice (checked over all springs)
        if self.n_springs > 1:
            pairs = np.sort(self.springs_ends, axis=1)
            key = pairs[:, 0] * (n + 1) + pairs[:, 1]
            order = np.argsort(key, kind="stable")
            dup = np.flatnonzero(key[order][1:] == key[order][:-1])
            if dup.size:
                later = order[dup + 1]
                earlier = order[dup]
                pick = int(np.argmin(np.maximum(later, earlier)))
                s, t = sorted((int(later[pick]), int(earlier[pick])), reverse=True)
                i, j = (int(v) for v in self.springs_ends[s])
                low, high = min(i, j), max(i, j)
                raise ModelError(
                    f"spring {s} duplicates spring {t}: both join particles {low} and {high}"
                )

    # ---------------------------------------------------------------- file I/O
    def to_dict(self) -> dict[str, Any]:
        """The model as a ``funicular-model`` version 1 document."""
        particles = []
        for i in range(self.n_particles):
            fx = self.fixed[i]
            entry: dict[str, Any] = {
                "position": self.positions[i].tolist(),
                "mass": float(self.masses[i]),
                "fixed": bool(fx[0]) if fx.all() or not fx.any() else fx.tolist(),
            }
            particles.append(entry)
        springs = []
        k, ea, q = self.springs_stiffness, self.springs_EA, self.springs_force_density
        for s in range(self.n_springs):
            entry = {"ends": self.springs_ends[s].tolist()}
            if not np.isnan(q[s]):
                entry["force_density"] = float(q[s])
            elif np.isnan(ea[s]):
                entry["stiffness"] = float(k[s])
            else:
                entry["EA"] = float(ea[s])
            if np.isnan(q[s]):
                entry["rest_length"] = float(self.springs_rest_lengths[s])
            entry["damping"] = float(self.springs_damping[s])
            entry["behavior"] = BEHAVIORS[int(self.springs_behavior[s])]
            if self.springs_groups[s]:
                entry["group"] = self.springs_groups[s]
            springs.append(entry)
        loads = [
            {"particle": int(i), "force": self.loads[i].tolist()}
            for i in np.flatnonzero(np.any(self.loads != 0, axis=1))
        ]
        doc: dict[str, Any] = {
            "format": MODEL_FORMAT,
            "version": MODEL_VERSION,
            "name": self.name,
            "units": dict(self.units),
            "gravity": self.gravity.tolist(),
            "particles": particles,
            "springs": springs,
            "loads": loads,
        }
        if self.faces:
            doc["faces"] = [list(f) for f in self.faces]
        return doc

    @classmethod
    def from_dict(cls, doc: Any) -> Model:
        """Build a model from a ``funicular-model`` document; raise :class:`ModelError`."""
        return _model_from_document(doc)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Model:
        """Read a model file (JSON); every problem is a :class:`ModelError` naming the item."""
        doc = read_json(path, "model")
        try:
            return cls.from_dict(doc)
        except ModelError as exc:
            raise ModelError(f"{path}: {exc}") from None

    def to_file(self, path: str | os.PathLike) -> None:
        """Write the model file atomically (temporary file, then rename)."""
        write_json_atomic(path, self.to_dict())


def read_json(path: str | os.PathLike, what: str) -> Any:
    """Read a JSON file, turning every failure into a :class:`ModelError`."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ModelError(f"cannot read {what} file {str(path)!r}: {reason}") from None
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise ModelError(
            f"{path} is not valid JSON: line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    except (ValueError, RecursionError) as exc:
        raise ModelError(f"{path} is not valid JSON: {exc}") from None


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a number")


def _model_from_document(doc: Any) -> Model:
    if not isinstance(doc, dict):
        raise ModelError(f"a model file must hold a JSON object, got {type(doc).__name__}")
    fmt = doc.get("format")
    if fmt != MODEL_FORMAT:
        raise ModelError(f"'format' must be {MODEL_FORMAT!r}, got {fmt!r}")
    version = doc.get("version")
    if not _is_number(version) or version != MODEL_VERSION:
        raise ModelError(
            f"unsupported model file version {version!r}; this funicular reads version 1"
        )
    name = doc.get("name", "")
    if name is None:
        name = ""
    if not isinstance(name, str):
        raise ModelError(f"'name' must be a string, got {name!r}")
    units = doc.get("units", DEFAULT_UNITS)
    if not isinstance(units, dict) or not all(
        isinstance(k, str) and isinstance(v, str) for k, v in units.items()
    ):
        raise ModelError(f"'units' must map quantity names to unit names, got {units!r}")
    units = {**DEFAULT_UNITS, **units}
    gravity = _vec3_value(doc.get("gravity", list(DEFAULT_GRAVITY)), "'gravity'")

    particles = doc.get("particles")
    if not isinstance(particles, list):
        raise ModelError(f"'particles' must be a list, got {type(particles).__name__}")
    n = len(particles)
    positions = np.zeros((n, 3))
    masses = np.ones(n)
    fixed = np.zeros((n, 3), bool)
    for i, p in enumerate(particles):
        if not isinstance(p, dict):
            raise ModelError(f"particle {i}: must be an object, got {p!r}")
        if "position" not in p:
            raise ModelError(f"particle {i}: missing 'position'")
        positions[i] = _vec3_value(p["position"], f"particle {i}: position")
        mass = _number_value(p.get("mass", 1.0), f"particle {i}: mass")
        if mass < 0:
            raise ModelError(
                f"particle {i}: mass must be a finite number >= 0, got {p.get('mass')!r}"
            )
        masses[i] = mass
        fixed[i] = _axes_mask(p.get("fixed", False), f"particle {i}")

    springs = doc.get("springs", [])
    if not isinstance(springs, list):
        raise ModelError(f"'springs' must be a list, got {type(springs).__name__}")
    m = len(springs)
    ends = np.zeros((m, 2), np.int64)
    k = np.full(m, np.nan)
    ea = np.full(m, np.nan)
    q = np.full(m, np.nan)
    rest = np.full(m, np.nan)
    damping = np.zeros(m)
    behavior = np.zeros(m, np.int8)
    groups = np.full(m, "", dtype=object)
    for s, sp in enumerate(springs):
        if not isinstance(sp, dict):
            raise ModelError(f"spring {s}: must be an object, got {sp!r}")
        e = sp.get("ends")
        if not isinstance(e, list) or len(e) != 2:
            raise ModelError(f"spring {s}: 'ends' must be two particle indices, got {e!r}")
        for c, v in enumerate(e):
            idx = _index_value(v, f"spring {s}: end")
            if not 0 <= idx < n:
                raise ModelError(
                    f"spring {s}: end {idx} is out of range (the model has {n} particles)"
                )
            ends[s, c] = idx
        has_k, has_ea = "stiffness" in sp, "EA" in sp
        if "force_density" in sp:
            _force_density_exclusive(
                s, {key: sp[key] for key in ("stiffness", "EA", "rest_length") if key in sp}
            )
            q[s] = _number_value(sp["force_density"], f"spring {s}: force density")
        elif has_k == has_ea:
            which = "both" if has_k else "neither"
            raise ModelError(f"spring {s}: give exactly one of 'stiffness' and 'EA', got {which}")
        elif has_k:
            k[s] = _number_value(sp["stiffness"], f"spring {s}: stiffness")
        else:
            ea[s] = _number_value(sp["EA"], f"spring {s}: EA")
        if sp.get("rest_length") is not None:
            rest[s] = _number_value(sp["rest_length"], f"spring {s}: rest length")
        damping[s] = _number_value(sp.get("damping", 0.0), f"spring {s}: damping")
        b = sp.get("behavior", "elastic")
        if not isinstance(b, str) or b not in BEHAVIORS:
            raise ModelError(
                f"spring {s}: unknown behavior {b!r}; expected one of "
                + ", ".join(repr(x) for x in BEHAVIORS)
            )
        behavior[s] = BEHAVIORS.index(b)
        g = sp.get("group", "")
        if not isinstance(g, str):
            raise ModelError(f"spring {s}: 'group' must be a string, got {g!r}")
        groups[s] = g

    loads = np.zeros((n, 3))
    load_list = doc.get("loads", [])
    if not isinstance(load_list, list):
        raise ModelError(f"'loads' must be a list, got {type(load_list).__name__}")
    for li, ld in enumerate(load_list):
        if not isinstance(ld, dict):
            raise ModelError(f"load {li}: must be an object, got {ld!r}")
        pi = _index_value(ld.get("particle"), f"load {li}: particle")
        if not 0 <= pi < n:
            raise ModelError(
                f"load {li}: particle {pi} does not exist (the model has {n} particles)"
            )
        _add_load(loads, pi, _vec3_value(ld.get("force"), f"load {li}: force"), f"load {li}")

    faces = doc.get("faces", [])
    if not isinstance(faces, list):
        raise ModelError(f"'faces' must be a list, got {type(faces).__name__}")
    face_list = []
    for f, face in enumerate(faces):
        if not isinstance(face, list):
            raise ModelError(f"face {f}: must be a list of particle indices, got {face!r}")
        face_list.append(tuple(_index_value(v, f"face {f}: index") for v in face))

    return Model(
        positions=positions,
        masses=masses,
        fixed=fixed,
        loads=loads,
        springs_ends=ends,
        springs_stiffness=k,
        springs_EA=ea,
        springs_force_density=q,
        springs_rest_lengths=rest,
        springs_damping=damping,
        springs_behavior=behavior,
        springs_groups=groups,
        gravity=gravity,
        faces=face_list,
        name=name,
        units=units,
    )
