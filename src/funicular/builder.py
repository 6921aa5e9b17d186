"""Build a model item by item: :class:`ModelBuilder`, then :meth:`ModelBuilder.build`.

The builder appends particles and springs into growable arrays (their room
doubles when full), so building a net of m springs one at a time copies each
value a bounded number of times; :meth:`~ModelBuilder.build` makes the frozen
:class:`~funicular.model.Model` (read-only arrays) and checks it once. Each
operation checks its arguments through :mod:`funicular.operations`, the same
functions the model's copying operations and the live session's edits use.

Examples
--------
A 3 × 3 net hung from two corners:

>>> from funicular import ModelBuilder, solve
>>> b = ModelBuilder(name="net", units={"length": "m", "force": "kN", "mass": "t"})
>>> ids = {(r, c): b.add_particle([c, r, 0.0], mass=0.1) for r in range(3) for c in range(3)}
>>> for (r, c), i in ids.items():
...     for nb in ((r + 1, c), (r, c + 1)):
...         if nb in ids:
...             _ = b.add_spring(i, ids[nb], stiffness=1e3)
>>> b.fix(ids[0, 0]); b.fix(ids[2, 2])
>>> b.set_load(ids[1, 1], [0.0, 0.0, -1.0])
>>> model = b.build()
>>> model.n_particles, model.n_springs, bool(solve(model).converged)
(9, 12, True)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from . import operations as _ops
from .model import DEFAULT_GRAVITY, DEFAULT_UNITS, Model
from .operations import Axes, Behavior

__all__ = ["ModelBuilder"]


class _Column:
    """A growable array of rows of one shape and dtype: appends in amortised constant time."""

    def __init__(self, row: tuple[int, ...], dtype: Any, fill: Any) -> None:
        self.data = np.full((8, *row), fill, dtype=dtype)
        self.fill = fill
        self.size = 0
        self.copied = 0  # values moved by growth, over the column's life (see ModelBuilder.copied)

    def reserve(self, size: int) -> None:
        if size > len(self.data):
            room = max(size, 2 * len(self.data))
            grown = np.full((room, *self.data.shape[1:]), self.fill, dtype=self.data.dtype)
            grown[: self.size] = self.data[: self.size]
            self.copied += self.data[: self.size].size
            self.data = grown

    def append(self, value: Any) -> None:
        self.reserve(self.size + 1)
        self.data[self.size] = value
        self.size += 1

    def extend(self, values: np.ndarray) -> None:
        self.reserve(self.size + len(values))
        self.data[self.size : self.size + len(values)] = values
        self.size += len(values)

    @property
    def values(self) -> np.ndarray:
        """The rows so far (a view: the builder's own, written by its operations)."""
        return self.data[: self.size]


_PARTICLES = {"positions": ((3,), float, 0.0), "masses": ((), float, 0.0)}
_PARTICLES |= {"fixed": ((3,), bool, False), "loads": ((3,), float, 0.0)}
_SPRINGS = {
    "springs_ends": ((2,), np.int64, 0),
    "springs_stiffness": ((), float, np.nan),
    "springs_EA": ((), float, np.nan),
    "springs_force_density": ((), float, np.nan),
    "springs_rest_lengths": ((), float, np.nan),
    "springs_damping": ((), float, 0.0),
    "springs_behavior": ((), np.int8, 0),
    "springs_groups": ((), object, ""),
}


class ModelBuilder:
    """Add particles and springs one at a time; :meth:`build` the frozen model.

    Parameters
    ----------
    gravity : (3,) float
        Gravitational acceleration acting on the masses (default (0, 0, -9.81)).
    name : str
    units : dict
        The units the user chose (``length``, ``force``, ``mass``); recorded, never converted.

    Attributes
    ----------
    gravity, name, units, faces
        Set them freely before :meth:`build` (``faces``: a list of index tuples).
    """

    def __init__(
        self,
        *,
        gravity: Sequence[float] = DEFAULT_GRAVITY,
        name: str = "",
        units: dict[str, str] | None = None,
    ) -> None:
        self.gravity = gravity
        self.name = name
        self.units = dict(DEFAULT_UNITS if units is None else units)
        self.faces: list[tuple[int, ...]] = []
        self._columns = {k: _Column(*spec) for k, spec in (_PARTICLES | _SPRINGS).items()}

    @classmethod
    def from_model(cls, model: Model) -> ModelBuilder:
        """A builder holding a copy of ``model``, to add to or change and build anew."""
        if not isinstance(model, Model):
            raise TypeError(f"from_model needs a Model, got {type(model).__name__}")
        new = cls(gravity=model.gravity.tolist(), name=model.name, units=model.units)
        new.faces = list(model.faces)
        for key, column in new._columns.items():
            column.extend(getattr(model, key))
        return new

    # ------------------------------------------------------------------ sizes
    @property
    def n_particles(self) -> int:
        """Particles so far."""
        return self._columns["positions"].size

    @property
    def n_springs(self) -> int:
        """Springs so far."""
        return self._columns["springs_ends"].size

    @property
    def copied(self) -> int:
        """Values moved so far by the arrays' growth (each append moves a bounded number)."""
        return sum(c.copied for c in self._columns.values())

    def __repr__(self) -> str:
        return f"<ModelBuilder: {self.n_particles} particles, {self.n_springs} springs>"

    # ------------------------------------------------------------- operations
    def add_particle(
        self,
        position: Sequence[float],
        *,
        mass: float = 1.0,
        fixed: Axes = False,
        load: Sequence[float] | None = None,
    ) -> int:
        """Append a particle; return its index.

        Parameters
        ----------
        position : 3 floats
        mass : float
            Lumped mass (>= 0, default 1); gravity acts on it.
        fixed : bool, str or 3 bools
            Restrained axes: ``True`` (all), ``"xz"``, or 3 booleans (default free).
        load : 3 floats, optional
            Point load, added to the weight.
        """
        i = self.n_particles
        p = _ops.particle_values(i, position, mass=mass, fixed=fixed, load=load)
        for key, value in zip(_PARTICLES, p, strict=True):
            self._columns[key].append(value)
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
        behavior: Behavior | str | int = "elastic",
        group: str = "",
    ) -> int:
        """Append a spring from particle ``i`` to ``j``; return its index.

        Give exactly one of ``stiffness`` (k, force per unit extension), ``EA``
        (axial rigidity, k = EA / rest length) and ``force_density`` (q: axial
        force q·l, tension for q > 0, compression for q < 0; no rest length,
        elastic). ``rest_length`` defaults to the distance between the particles;
        ``damping`` acts along the spring; ``behavior`` is a
        :class:`~funicular.operations.Behavior`, its code or its name
        (``"elastic"``, ``"tension_only"``, ``"compression_only"``); ``group`` names
        a set of springs for later edits. The arguments are checked here, the ends
        (that they exist, differ and join no pair twice) by :meth:`build`.
        """
        s = self.n_springs
        v = _ops.spring_values(
            s,
            i,
            j,
            stiffness=stiffness,
            EA=EA,
            rest_length=rest_length,
            force_density=force_density,
            damping=damping,
            behavior=behavior,
            group=group,
        )
        for key, value in zip(_SPRINGS, v, strict=True):
            self._columns[key].append(value)
        return s

    def fix(self, i: int | Sequence[int], axes: Axes = True) -> None:
        """Restrain particle ``i`` (or each of several) on ``axes`` (``True`` = all, ``"xz"``,
        or 3 booleans)."""
        rows = _ops.rows(self.n_particles, i)
        _ops.fix_rows(self._columns["fixed"].values, rows, _ops.axes(rows, axes))

    def release(self, i: int | Sequence[int], axes: Axes = True) -> None:
        """Free particle ``i`` (or each of several) on ``axes``."""
        rows = _ops.rows(self.n_particles, i)
        _ops.release_rows(self._columns["fixed"].values, rows, _ops.axes(rows, axes))

    def set_load(self, i: int | Sequence[int], force: Sequence[float]) -> None:
        """Set (replace) the point load on particle ``i`` (or on each of several)."""
        rows = _ops.rows(self.n_particles, i)
        _ops.set_load_rows(self._columns["loads"].values, rows, _ops.load_vector(rows, force))

    def add_load(self, i: int | Sequence[int], force: Sequence[float]) -> None:
        """Add ``force`` to the point load on particle ``i`` (or on each of several)."""
        rows = _ops.rows(self.n_particles, i)
        _ops.add_load_rows(self._columns["loads"].values, rows, _ops.load_vector(rows, force))

    # ------------------------------------------------------------------ build
    def build(self) -> Model:
        """The model built so far: frozen (read-only arrays), checked once.

        The builder is left as it was, so it may go on and build again.
        Raises :class:`~funicular.errors.ModelError` naming the first offending item.
        """
        arrays = {key: column.values for key, column in self._columns.items()}
        return Model(
            **arrays,
            gravity=self.gravity,
            faces=self.faces,
            name=self.name,
            units=self.units,
        )
