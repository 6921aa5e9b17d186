"""Element kinds: the terms of the energy the solvers minimise, one module per kind.

A model's energy is a sum over its element sets (:func:`element_sets`), each following
the :class:`~funicular.elements.base.ElementSet` protocol. Today's kinds:

- :mod:`~funicular.elements.springs` — axial springs (elastic, tension-only,
  compression-only);
- :mod:`~funicular.elements.force_density` — members whose force is q·l.

(Rods that bend and twist, with their sections and joints, are
:mod:`~funicular.elements.rods`, ``docs/elements.md``.) The first two live in the
model's spring table (the file's ``springs`` block) and are handed out as views per
kind. A kind of one's own joins a model with :func:`with_elements`; the
static solver, the structure's sparsity pattern and the analysis take it from there
(``docs/extending.md`` shows one).

>>> from funicular.examples import chain
>>> [(s.kind, len(s)) for s in element_sets(chain(4))]
[('spring', 4)]
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING

import numpy as np

from ..assembly import Springs, particles_spring_forces, springs_axial_forces, springs_vectors
from ..errors import ModelError
from .base import (
    TREATMENTS,
    AxialMembers,
    ElementSet,
    Polyline,
    combined_springs,
    polylines,
    psd_part,
)
from .force_density import ForceDensityMembers, force_density_set
from .springs import AxialSprings, springs_set

if TYPE_CHECKING:
    from ..model import Model

__all__ = [
    "TABLE_KINDS",
    "TREATMENTS",
    "AxialMembers",
    "AxialSprings",
    "ElementSet",
    "ForceDensityMembers",
    "Polyline",
    "axial_part",
    "carry_elements",
    "element_sets",
    "general_sets",
    "internal_forces",
    "is_linear",
    "joined_pairs",
    "spring_table",
    "springs_without",
    "member_forces",
    "own_sets",
    "polylines",
    "psd_part",
    "refuse_constraints",
    "with_elements",
]

TABLE_KINDS = (ForceDensityMembers, AxialSprings)
"""The kinds stored in the model's spring table, in the order their checks of its rows
(``check_table``) run when a model is validated."""

_EXTRA = "_extra_elements"  # where a model holds the sets added by with_elements


def element_sets(model: Model) -> tuple[ElementSet, ...]:
    """The model's element sets: its springs, its force-density members (each where there
    are any), then the sets added by :func:`with_elements`, in that order."""
    fd = model.springs_is_force_density
    sets: list[ElementSet] = []
    rows = np.flatnonzero(~fd)
    if len(rows):
        sets.append(springs_set(model, rows))
    rows = np.flatnonzero(fd)
    if len(rows):
        sets.append(force_density_set(model, rows))
    return (*sets, *own_sets(model))


def own_sets(model: Model) -> tuple[ElementSet, ...]:
    """The element sets added to ``model`` with :func:`with_elements` (empty for most
    models: one test, no import of any kind's module)."""
    return model.__dict__.get(_EXTRA, ())


def with_elements(model: Model, *sets: ElementSet) -> Model:
    """A copy of ``model`` with element ``sets`` of one's own kinds added to its energy.

    The copy carries them through :meth:`~funicular.model.Model.copy`,
    :meth:`~funicular.model.Model.replace` and the topology operations (which renumber
    their particles, :func:`carry_elements`).

    Raises
    ------
    ModelError
        A set's ``particles`` is not (m, arity) or names a particle the model lacks.
    """
    n = model.n_particles
    for s in sets:
        p = np.asarray(s.particles)
        if p.ndim != 2 or p.shape[1] != s.arity or not np.issubdtype(p.dtype, np.integer):
            raise ModelError(
                f"element set {s.kind!r}: particles must be integers of shape (m, {s.arity}), "
                f"got {p.shape}"
            )
        bad = np.flatnonzero(((p < 0) | (p >= n)).any(axis=1))
        if len(bad):
            j = int(bad[0])
            raise ModelError(
                f"element set {s.kind!r}: element {j} names particle "
                f"{int(p[j][(p[j] < 0) | (p[j] >= n)][0])}, which does not exist "
                f"(the model has {n} particles)"
            )
    out = model.copy()
    out.__dict__[_EXTRA] = (*own_sets(model), *sets)
    return out


def carry_elements(
    source: Model, target: Model, mapping: np.ndarray | None = None, what: str = "the edit"
) -> Model:
    """``target`` holding the sets ``source`` was given by :func:`with_elements` (in place
    of any it holds), their particles renumbered by ``mapping`` where given.

    ``mapping`` (n_source,) is each old particle's new number, −1 for one removed. A set
    is renumbered by its own ``renumbered(mapping)`` where it has one, else as a shallow
    copy with ``particles`` replaced.

    Raises
    ------
    ModelError
        An element names a removed particle (a set is not cut), a set cannot be
        renumbered, or an element names a particle ``target`` lacks (``what`` says which
        operation).
    """
    sets = source.__dict__.get(_EXTRA, ())
    if mapping is not None:
        sets = tuple(_renumbered(s, np.asarray(mapping, np.int64), what) for s in sets)
    out = target.copy()
    out.__dict__.pop(_EXTRA, None)
    return with_elements(out, *sets) if sets else out


def _renumbered(s: ElementSet, mapping: np.ndarray, what: str) -> ElementSet:
    p = np.asarray(s.particles, np.int64).reshape(len(s), s.arity)
    new = mapping[p]
    gone = np.flatnonzero((new < 0).any(axis=1))
    if len(gone):
        j = int(gone[0])
        i = int(p[j][new[j] < 0][0])
        raise ModelError(
            f"{what}: particle {i} is in element {j} of the {s.kind!r} set added by "
            "with_elements, which an edit does not cut; remove it from the set first"
        )
    if np.array_equal(new, p):
        return s
    own = getattr(s, "renumbered", None)
    if own is not None:
        return own(mapping)
    out = copy.copy(s)
    try:
        out.particles = new
    except AttributeError:
        raise ModelError(
            f"{what}: the {s.kind!r} set cannot be renumbered (its particles cannot be "
            "set; give it a renumbered(mapping) method)"
        ) from None
    return out


def _in_table(s: ElementSet) -> bool:
    """Whether ``s`` is axial members stored in the model's spring table."""
    return isinstance(s, AxialMembers) and s.index is not None


def axial_part(sets: tuple[ElementSet, ...], m: int | None = None) -> Springs:
    """The axial sets stored in the spring table as one table, in the model's order: what
    the spring kernels (compiled or NumPy) evaluate in one pass."""
    return combined_springs(tuple(s for s in sets if _in_table(s)), m)


def spring_table(model: Model, what: str) -> Springs:
    """The model's axial sets as one spring table, for ``what`` (a caller that evaluates
    the spring table alone; the package's solvers, dynamics and design take every set).

    Raises
    ------
    ModelError
        The model holds elements of another kind, which ``what`` does not evaluate.
    """
    sets = element_sets(model)
    others = general_sets(sets)
    if others:
        raise ModelError(
            f"{what} cannot evaluate the model's {len(others[0])} {others[0].kind!r} elements "
            "(only springs and force-density members)"
        )
    return axial_part(sets, model.n_springs)


def is_linear(model: Model) -> bool:
    """True when the model has elements and every set is ``linear`` (a force linear in
    the positions) and stored in its spring table: its equilibrium solves the table's
    one q-weighted Laplacian (the static solver's and the design's linear route)."""
    sets = element_sets(model)
    return bool(sets) and all(getattr(s, "linear", False) and s.index is not None for s in sets)


def springs_without(model: Model, attribute: str) -> np.ndarray:
    """(m,) bool: the rows of ``model``'s spring table whose element kind does not define
    its members by ``attribute`` (its ``law``: ``rest_length``, ``stiffness``, ``EA`` for
    springs, ``force_density`` for force-density members). What an edit or a design
    parameter of that attribute asks before it touches a member.

    >>> from funicular import ModelBuilder
    >>> b = ModelBuilder()
    >>> _ = [b.add_particle([i, 0, 0], fixed=i == 0) for i in range(3)]
    >>> _ = b.add_spring(0, 1, stiffness=1.0), b.add_spring(1, 2, force_density=2.0)
    >>> springs_without(b.build(), "rest_length").tolist()
    [False, True]
    """
    has = np.zeros(model.n_springs, bool)
    for s in element_sets(model):
        if s.index is not None and attribute in getattr(s, "law", {}):
            has[s.index] = True
    return ~has


def general_sets(sets: tuple[ElementSet, ...]) -> tuple[ElementSet, ...]:
    """The sets the spring kernels do not cover (every set but the spring table's, axial
    members with arrays of their own included): evaluated through the protocol."""
    return tuple(s for s in sets if not _in_table(s))


def joined_pairs(model: Model) -> np.ndarray:
    """(k, 2) particle pairs the elements join: the spring table's ends, then each further
    set's tuples as chains (p0–p1, p1–p2, ...). What connectivity is computed over."""
    pairs = [model.springs_ends]
    for s in general_sets(element_sets(model)):
        p = np.asarray(s.particles, np.int64).reshape(len(s), s.arity)
        pairs.extend(p[:, [a, a + 1]] for a in range(s.arity - 1))
    return pairs[0] if len(pairs) == 1 else np.concatenate(pairs)


def internal_forces(model: Model, x: np.ndarray) -> np.ndarray:
    """The forces (n, 3) all of ``model``'s element sets exert on the particles at ``x``."""
    sets = element_sets(model)
    springs = axial_part(sets, model.n_springs)
    d, lengths = springs_vectors(x, springs.ends)
    axial = springs_axial_forces(lengths, springs)[0]
    out = particles_spring_forces(model.n_particles, springs.ends, d, lengths, axial)
    for s in general_sets(sets):
        out = out + s.forces(x)
    return out


def member_forces(model: Model, x: np.ndarray) -> dict[str, np.ndarray]:
    """Each element set's member forces at ``x``, by kind (sets of one kind joined)."""
    out: dict[str, list[np.ndarray]] = {}
    for s in element_sets(model):
        out.setdefault(s.kind, []).append(np.asarray(s.member_forces(x), float))
    return {kind: np.concatenate(parts) for kind, parts in out.items()}


def refuse_constraints(sets: tuple[ElementSet, ...], what: str) -> None:
    """Refuse, by name, constraint sets (rigid links) that ``what`` cannot hold: their
    protocol energy and forces are zero, so evaluating them would silently drop them.

    Raises
    ------
    ModelError
        A set among ``sets`` is a constraint.
    """
    for s in sets:
        if getattr(s, "constraint", False):
            raise ModelError(
                f"{what} cannot hold the model's {len(s)} {s.kind!r} constraints: rigid "
                "links are held by the static solver only (solve the model, or replace the "
                "links by stiff springs)"
            )
