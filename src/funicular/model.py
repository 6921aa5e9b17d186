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

import os
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from ._model_checks import check_model, check_positions, check_springs
from ._validate import BEHAVIORS, LARGEST
from ._validate import add_load as _add_load
from ._validate import array as _array
from ._validate import axes_mask as _axes_mask
from ._validate import behaviors as _behaviors
from ._validate import block as _block
from ._validate import column as _column
from ._validate import force_density_exclusive as _force_density_exclusive
from ._validate import index as _index_value
from ._validate import norms as _norms
from ._validate import number as _number_value
from ._validate import text as _text
from ._validate import vec3 as _vec3_value
from .errors import ModelError
from .io.atomic import atomic_output, atomic_paths, write_json_atomic, write_text_atomic
from .topology import TopologyOperations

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


class Model(TopologyOperations):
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
        self.faces: list[tuple[int, ...]] = [tuple(map(int, f)) for f in (faces or [])]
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
        check_springs(candidate, only=slice(s, s + 1))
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

    # Arrays per spring and per particle, in the order the topology operations
    # (funicular.topology) carry them.
    _SPRING_ARRAYS = SPRING_ARRAYS
    _PARTICLE_ARRAYS = ("positions", "masses", "fixed", "loads")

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
        check_model(self)

    # ---------------------------------------------------------------- file I/O
    def to_dict(self) -> dict[str, Any]:
        """The model as a ``funicular-model`` version 1 document (see :mod:`.io.model_file`)."""
        from .io.model_file import model_document

        return model_document(self)

    @classmethod
    def from_dict(cls, doc: Any) -> Model:
        """Build a model from a ``funicular-model`` document; raise :class:`ModelError`."""
        from .io.model_file import model_from_document

        return model_from_document(doc)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> Model:
        """Read a model file (JSON); every problem is a :class:`ModelError` naming the item."""
        from .io.model_file import read_model

        return read_model(path)

    def to_file(self, path: str | os.PathLike) -> None:
        """Write the model file atomically (temporary file, then rename)."""
        from .io.model_file import write_model

        write_model(path, self)


def __getattr__(name: str) -> Any:
    """``read_json`` and the file format's name, from :mod:`funicular.io.model_file`."""
    if name in ("read_json", "MODEL_FORMAT", "MODEL_VERSION"):
        from .io import model_file

        return getattr(model_file, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
