"""The model: what the designer draws, frozen.

Particles, springs and loads held as flat, read-only numpy arrays (structure
of arrays). Build one with :class:`~funicular.builder.ModelBuilder` (or give
the arrays at once); change one by its copying operations (``with_*``,
``without_particle``, ``subdivided``, ``replace``), which return a new model.
Reading and writing model files is :mod:`funicular.io.model_file`.

Examples
--------
Two supports and one hanging mass:

>>> from funicular import ModelBuilder, solve
>>> b = ModelBuilder(name="one mass")
>>> a = b.add_particle([0, 0, 0], mass=0.0, fixed=True)
>>> m = b.add_particle([1, 0, 0], mass=2.0)
>>> c = b.add_particle([2, 0, 0], mass=0.0, fixed=True)
>>> b.add_spring(a, m, stiffness=1e4)
0
>>> b.add_spring(m, c, stiffness=1e4)
1
>>> model = b.build()
>>> r = solve(model)
>>> bool(r.converged), round(float(r.reactions[[a, c], 2].sum()), 6)
(True, 19.62)
>>> model.positions.flags.writeable
False
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from . import operations as _ops
from ._model_checks import check_model, check_positions
from ._validate import BEHAVIORS, LARGEST
from ._validate import array as _array
from ._validate import behaviors as _behaviors
from ._validate import block as _block
from ._validate import column as _column
from ._validate import index as _index_value
from ._validate import norms as _norms
from .elements import carry_elements
from .errors import ModelError
from .io.atomic import atomic_output, atomic_paths, write_json_atomic, write_text_atomic
from .operations import Axes, Behavior
from .topology import TopologyOperations

__all__ = [
    "BEHAVIORS",
    "Behavior",
    "ELASTIC",
    "TENSION_ONLY",
    "COMPRESSION_ONLY",
    "DEFAULT_UNITS",
    "FrozenModelError",
    "SPRING_ARRAYS",
    "LARGEST",
    "Model",
    "check_positions",
    "write_json_atomic",
    "write_text_atomic",
    "atomic_output",
    "atomic_paths",
]


class FrozenModelError(ModelError, AttributeError):
    """An attribute of a built :class:`Model` was reassigned: use
    :meth:`Model.replace` (or the ``with_*`` and topology operations) for a new model."""


ELASTIC, TENSION_ONLY, COMPRESSION_ONLY = (
    Behavior.ELASTIC,
    Behavior.TENSION_ONLY,
    Behavior.COMPRESSION_ONLY,
)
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
#: What :meth:`Model.replace` carries over (the constructor's arguments but ``validate``).
_ARGUMENTS = (
    "positions",
    "masses",
    "fixed",
    "loads",
    *SPRING_ARRAYS,
    "gravity",
    "faces",
    "name",
    "units",
)


class Model(TopologyOperations):
    """A particle-spring model (structure of arrays), frozen: its arrays are read-only and
    its attributes cannot be reassigned (:class:`FrozenModelError`); :meth:`replace`, the
    ``with_*`` and the topology operations make a new model instead.

    Parameters are keyword-only arrays; every one may be omitted to start empty.
    To build one item by item use :class:`~funicular.builder.ModelBuilder`.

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
        for value in self.__dict__.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False  # each array is the model's own (made above)
        self.__dict__["_frozen"] = True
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

    # ------------------------------------------------------- copying edits
    def copy(self) -> Model:
        """A copy: the arrays are read-only, so the two share them; faces and units are copied."""
        new = Model.__new__(Model)
        new.__dict__.update(self.__dict__)
        new.__dict__["faces"] = list(self.faces)
        new.__dict__["units"] = dict(self.units)
        return new

    def replace(self, *, validate: bool = True, **changes: Any) -> Model:
        """A new model with the arrays (or name, units, gravity, faces) in ``changes`` replaced.

        Keyword arguments as the constructor's; the new model is checked unless
        ``validate`` is False.

        >>> from funicular.examples import chain
        >>> m = chain(3)
        >>> damped = m.replace(springs_damping=[2.0, 2.0, 2.0])
        >>> damped.springs_damping.tolist(), m.springs_damping.tolist()
        ([2.0, 2.0, 2.0], [0.0, 0.0, 0.0])
        """
        unknown = sorted(set(changes) - set(_ARGUMENTS))
        if unknown:
            raise ModelError(
                f"replace: unknown argument {unknown[0]!r}; use "
                + ", ".join(repr(a) for a in _ARGUMENTS)
            )
        arguments = {name: getattr(self, name) for name in _ARGUMENTS}
        arguments["faces"] = list(self.faces)
        arguments["units"] = dict(self.units)
        arguments.update(changes)
        new = Model(**arguments, validate=validate)
        return carry_elements(self, new, what="replace")  # the sets of with_elements

    def with_fixed(self, i: int | Sequence[int], axes: Axes = True) -> Model:
        """A copy with particle ``i`` (or each of several) restrained on ``axes`` as well.

        ``axes``: ``True`` (all), a string such as ``"xz"``, or 3 booleans.
        """
        rows = _ops.rows(self.n_particles, i)
        fixed = self.fixed.copy()
        _ops.fix_rows(fixed, rows, _ops.axes(rows, axes))
        return self._with(fixed=fixed)

    def with_released(self, i: int | Sequence[int], axes: Axes = True) -> Model:
        """A copy with particle ``i`` (or each of several) freed on ``axes``."""
        rows = _ops.rows(self.n_particles, i)
        fixed = self.fixed.copy()
        _ops.release_rows(fixed, rows, _ops.axes(rows, axes))
        return self._with(fixed=fixed)

    def with_load(self, i: int | Sequence[int], force: Sequence[float]) -> Model:
        """A copy in which the point load on particle ``i`` (or each of several) is ``force``."""
        rows = _ops.rows(self.n_particles, i)
        loads = self.loads.copy()
        _ops.set_load_rows(loads, rows, _ops.load_vector(rows, force))
        return self._with(loads=loads)

    def with_added_load(self, i: int | Sequence[int], force: Sequence[float]) -> Model:
        """A copy in which ``force`` is added to the point load on particle ``i`` (or each)."""
        rows = _ops.rows(self.n_particles, i)
        loads = self.loads.copy()
        _ops.add_load_rows(loads, rows, _ops.load_vector(rows, force))
        return self._with(loads=loads)

    def _with(self, **arrays: np.ndarray) -> Model:
        """A checked copy with ``arrays`` (owned by the copy) in place of its own."""
        out = self.copy()
        for name, value in arrays.items():
            value.flags.writeable = False
            out.__dict__[name] = value
        out.validate()
        return out

    def __setattr__(self, name: str, value: Any) -> None:
        # a built model is frozen: an edit makes a new one (replace, with_*, topology)
        if self.__dict__.get("_frozen", False):
            raise FrozenModelError(
                f"a Model is frozen: its attribute {name!r} cannot be reassigned; "
                f"make a new model with model.replace({name}=...)"
            )
        object.__setattr__(self, name, value)

    def __delattr__(self, name: str) -> None:
        raise FrozenModelError(
            f"a Model is frozen: its attribute {name!r} cannot be deleted; "
            "make a new model with model.replace(...)"
        )

    def _assigned(self, **values: Any) -> Model:
        """A copy with ``values`` in place of its attributes, unchecked (the package's own
        staged edits, which check once they are done); arrays are kept as read-only
        copies where they were writeable."""
        out = self.copy()
        for name, value in values.items():
            if isinstance(value, np.ndarray) and value.flags.writeable:
                value = value.copy()
                value.flags.writeable = False
            out.__dict__[name] = value
        return out

    def __setstate__(self, state: dict[str, Any]) -> None:
        for value in state.values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False
        self.__dict__.update(state)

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
