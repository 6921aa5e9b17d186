"""The element protocol: what one kind of element declares, and the axial members' base.

The energy the solvers minimise is a sum over element sets. An :class:`ElementSet` is
one kind's elements over the model's particles, as flat arrays (structure of arrays):
its ``particles`` (m, arity) tuples, its energy, the forces it exerts (minus the energy
gradient), its Hessian blocks over each tuple's 3·arity coordinates, the member forces
it reports, whether its energy is convex, and what an exporter writes for each element.
The structure's sparsity pattern and block scatter are built from the union of all
sets' particle tuples (:func:`funicular.structure.structure_of`).

:class:`AxialMembers` is the shared base of the two-particle axial kinds (springs,
force-density members): they keep the compact 3×3 form [[K, −K], [−K, K]] of their
blocks and are evaluated together by the spring kernels (:mod:`funicular.assembly`),
compiled or NumPy, in the order of the model's spring table, so that splitting the
table into kinds changes no number.
"""

from __future__ import annotations

from typing import ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from ..assembly import (
    Springs,
    particles_spring_forces,
    springs_axial_forces,
    springs_energy,
    springs_stiffness_blocks,
    springs_vectors,
)

__all__ = ["AxialMembers", "ElementSet", "Polyline", "TREATMENTS", "polylines", "psd_part"]

TREATMENTS = ("exact", "pd")
"""The Hessian treatments a set answers: the exact Hessian, or a positive semi-definite
one (what the static solver falls back to where the exact one is not definite)."""


@runtime_checkable
class ElementSet(Protocol):
    """One kind's elements: m tuples of ``arity`` particles and what they contribute.

    Attributes
    ----------
    kind : str
        The kind's name (``"spring"``, ``"force_density"``): what reports and exports
        call its elements.
    file_block : str
        The model file's block its elements are read from and written to.
    arity : int
        Particles per element.
    convex : bool
        True when the set's energy is convex in the positions (the static solver may
        then trust its exact Hessian to be positive semi-definite).
    particles : (m, arity) int
        Each element's particles.
    index : (m,) int or None
        Rows of the model's spring table the elements are stored in (None: the set
        holds its own arrays).
    """

    kind: str
    file_block: str
    arity: int
    convex: bool
    particles: np.ndarray
    index: np.ndarray | None

    def __len__(self) -> int:
        """Number of elements m."""
        ...

    def energy(self, x: np.ndarray) -> float:
        """The set's energy at positions ``x`` (n, 3)."""
        ...

    def forces(self, x: np.ndarray) -> np.ndarray:
        """The forces (n, 3) the set exerts on every particle: minus its energy gradient."""
        ...

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        """Hessian blocks (m, 3·arity, 3·arity), coordinates ordered particle by particle
        (p0x, p0y, p0z, p1x, ...); ``treatment="pd"`` returns positive semi-definite ones."""
        ...

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        """(m,) the force each element reports (+ tension)."""
        ...

    def scaled(self, factor: float) -> ElementSet:
        """The same set with every stiffness times ``factor`` (a continuation stage)."""
        ...

    def attributes(self, j: int) -> list[tuple[str, float]]:
        """What defines element ``j``, as (attribute, value) pairs an exporter writes and a
        reader gives back."""
        ...


class Polyline(NamedTuple):
    """One element as the drawing exports (DXF, 3dm, glTF, OBJ, COMPAS JSON) write it.

    ``kind`` names its set, ``element`` its row there, ``particles`` (k,) the particles
    it passes through in order, ``force`` its reported member force (+ tension) and
    ``attributes`` the (name, value) pairs written beside it (what defines it, then what
    the kind reports, such as moments).
    """

    kind: str
    element: int
    particles: np.ndarray
    force: float
    attributes: list[tuple[str, float]]


def polylines(elements: ElementSet, x: np.ndarray) -> list[Polyline]:
    """The polylines an exporter draws for a set at positions ``x``.

    A set that has a ``polylines(x)`` method of its own (a rod drawn as one line along its
    chain, say) gives them; any other set gives one polyline per element through its
    particles in order, with its :meth:`~ElementSet.member_forces` and
    :meth:`~ElementSet.attributes`.
    """
    own = getattr(elements, "polylines", None)
    if own is not None:
        return list(own(x))
    forces = np.asarray(elements.member_forces(x), float).reshape(len(elements))
    ends = np.asarray(elements.particles, np.int64).reshape(len(elements), elements.arity)
    return [
        Polyline(elements.kind, j, ends[j], float(forces[j]), list(elements.attributes(j)))
        for j in range(len(elements))
    ]


def _first_of(mask: np.ndarray) -> int:
    """The first True of ``mask``."""
    return int(np.argmax(mask))


def psd_part(blocks: np.ndarray) -> np.ndarray:
    """The nearest positive semi-definite blocks: symmetric blocks with their negative
    eigenvalues set to zero (a ``"pd"`` treatment for any kind)."""
    values, vectors = np.linalg.eigh(blocks)
    return np.einsum("mij,mj,mkj->mik", vectors, np.maximum(values, 0.0), vectors)


class AxialMembers:
    """Two-particle axial members stored in the model's spring table.

    Parameters
    ----------
    springs : Springs
        The members' arrays (ends, effective stiffness, rest lengths, behaviours,
        damping), as :mod:`funicular.assembly` takes them.
    index : (m,) int or None
        Their rows in the model's spring table (None: after it, in this order).
    law : dict of str to (m,) float
        The arrays that define each member in a file (``stiffness``, ``EA``,
        ``rest_length``, ``force_density``); NaN where a member does not use one.
    """

    kind: ClassVar[str] = "axial"
    file_block: ClassVar[str] = "springs"
    arity: ClassVar[int] = 2
    convex: bool = False
    linear: ClassVar[bool] = False  # True where each member's force is linear in x

    def __init__(
        self,
        springs: Springs,
        index: np.ndarray | None = None,
        law: dict[str, np.ndarray] | None = None,
    ) -> None:
        self.springs = springs
        self.particles = springs.ends
        self.index = index
        self.law = {} if law is None else law

    def __len__(self) -> int:
        return len(self.springs.ends)

    @staticmethod
    def check_table(model, sl: slice, offset: int) -> None:
        """Check the kind's rows of ``model``'s spring table within ``sl`` (spring numbers
        from ``offset``), raising :class:`~funicular.errors.ModelError` naming the first
        bad one: what :meth:`~funicular.model.Model.validate` asks of each kind in
        :data:`~funicular.elements.TABLE_KINDS` (none by default)."""

    def __repr__(self) -> str:
        return f"<{type(self).__name__}: {len(self)} {self.kind} members>"

    def energy(self, x: np.ndarray) -> float:
        """Σ ½ k e² over the members that carry force."""
        return springs_energy(springs_vectors(x, self.springs.ends)[1], self.springs)

    def forces(self, x: np.ndarray) -> np.ndarray:
        """The members' pulls summed on the particles (n, 3)."""
        d, lengths = springs_vectors(x, self.springs.ends)
        axial = springs_axial_forces(lengths, self.springs)[0]
        return particles_spring_forces(len(x), self.springs.ends, d, lengths, axial)

    def hessian_blocks(self, x: np.ndarray, treatment: str = "exact") -> np.ndarray:
        """The 6×6 blocks [[K, −K], [−K, K]] of the members (as in :mod:`funicular.assembly`)."""
        d, lengths = springs_vectors(x, self.springs.ends)
        axial, active = springs_axial_forces(lengths, self.springs)
        return springs_stiffness_blocks(
            d, lengths, axial, active, self.springs, treatment=treatment
        )

    def member_forces(self, x: np.ndarray) -> np.ndarray:
        """(m,) axial forces, + tension, 0 for slack members."""
        return springs_axial_forces(springs_vectors(x, self.springs.ends)[1], self.springs)[0]

    def scaled(self, factor: float) -> AxialMembers:
        """The members with every stiffness times ``factor``."""
        springs = self.springs._replace(k=self.springs.k * factor)
        return type(self)(springs, self.index, self.law)

    def attributes(self, j: int) -> list[tuple[str, float]]:
        """The file's attributes of member ``j``: those of :attr:`law` it uses."""
        return [(name, float(v[j])) for name, v in self.law.items() if not np.isnan(v[j])]


def combined_springs(sets: tuple[AxialMembers, ...], m: int | None = None) -> Springs:
    """The axial sets' arrays as one spring table: each set's rows at its ``index`` (the
    model's order), then the sets without an index, appended in turn."""
    stored = [s for s in sets if s.index is not None]
    table = m if m is not None else sum(len(s) for s in stored)
    own = [s for s in sets if s.index is None]
    total = table + sum(len(s) for s in own)
    if len(sets) == 1 and sets[0].index is not None and len(sets[0]) == total:
        if np.array_equal(sets[0].index, np.arange(total)):
            return sets[0].springs
    if not sets:
        empty = np.zeros(0)
        return Springs(np.zeros((0, 2), np.int64), empty, empty, np.zeros(0, np.int8), empty)
    out = {}
    for f in Springs._fields:
        sample = getattr(sets[0].springs, f)
        out[f] = np.zeros((total, *sample.shape[1:]), sample.dtype)
    start = table
    for s in sets:
        rows = s.index if s.index is not None else np.arange(start, start + len(s))
        if s.index is None:
            start += len(s)
        for f in Springs._fields:
            out[f][rows] = getattr(s.springs, f)
    return Springs(**{f: np.ascontiguousarray(v) for f, v in out.items()})
