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

import numpy as np

from ..assembly import Springs, particles_spring_forces, springs_axial_forces, springs_vectors
from ..errors import ModelError
from ..model import Model
from .base import TREATMENTS, AxialMembers, ElementSet, combined_springs, psd_part
from .force_density import ForceDensityMembers, force_density_set
from .springs import AxialSprings, springs_set

__all__ = [
    "TREATMENTS",
    "AxialMembers",
    "AxialSprings",
    "ElementSet",
    "ForceDensityMembers",
    "axial_part",
    "element_sets",
    "general_sets",
    "internal_forces",
    "is_linear",
    "joined_pairs",
    "spring_table",
    "member_forces",
    "psd_part",
    "with_elements",
]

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
    return (*sets, *model.__dict__.get(_EXTRA, ()))


def with_elements(model: Model, *sets: ElementSet) -> Model:
    """A copy of ``model`` with element ``sets`` of one's own kinds added to its energy.

    The copy carries them through :meth:`~funicular.model.Model.copy`; edits that build a
    new model from its arrays (``replace``, topology operations) leave them out.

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
    out.__dict__[_EXTRA] = (*model.__dict__.get(_EXTRA, ()), *sets)
    return out


def axial_part(sets: tuple[ElementSet, ...], m: int | None = None) -> Springs:
    """The two-particle axial sets as one spring table, in the model's order: what the
    spring kernels (compiled or NumPy) evaluate in one pass."""
    return combined_springs(tuple(s for s in sets if isinstance(s, AxialMembers)), m)


def spring_table(model: Model, what: str) -> Springs:
    """The model's axial sets as one spring table, for ``what`` (a solver that evaluates
    the spring table alone: the time integrators, the design's forward solve).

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
    the positions): its equilibrium solves one linear system."""
    sets = element_sets(model)
    return bool(sets) and all(getattr(s, "linear", False) for s in sets)


def general_sets(sets: tuple[ElementSet, ...]) -> tuple[ElementSet, ...]:
    """The sets the spring kernels do not cover: evaluated through the protocol."""
    return tuple(s for s in sets if not isinstance(s, AxialMembers))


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
