"""Everything derived from topology and supports alone.

A :class:`Structure` maps particles' degrees of freedom (3 per particle) to
the free unknowns of the linear systems, holds the sparsity pattern (CSR) of
the stiffness matrix over the free unknowns, and the scatter that adds each
spring's 6×6 block and each particle's diagonal into that pattern. Element sets
beyond the spring table (:mod:`funicular.elements`) add their particle tuples: the
pattern couples every pair of particles within a tuple, and each set gets the slots of
its blocks (:func:`structure_of`). It is built once per topology and reused while
only values (positions, stiffness, rest lengths, loads) change.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import kernels

__all__ = [
    "SCATTER_COMPILED_FROM",
    "BlockScatter",
    "Structure",
    "build_structure",
    "element_tuples",
    "structure_of",
]

SCATTER_COMPILED_FROM = 100_000
"""Springs from which the block scatter alone is reason to import numba (under the
kernels' ``auto``): it saves a fraction of a microsecond per spring and assembly, and a
static solve assembles a few dozen times, so below this importing numba costs more.
Where numba is imported already, the compiled scatter runs from the kernels' own size."""


@dataclass(frozen=True, eq=False)
class Structure:
    """Index maps and sparsity of one topology.

    Attributes
    ----------
    n_particles, n_springs : int
    free : (n, 3) bool
        True where a degree of freedom is free (not restrained).
    dof_index : (3n,) int
        Position of each particle dof among the free unknowns, -1 where fixed.
    free_dofs : (nf,) int
        Flat dof numbers (3·i + axis) of the free unknowns.
    indptr, indices : CSR pattern (nf + 1,), (nnz,)
        Sparsity of the stiffness matrix over the free unknowns.
    spring_slots : (m, 36) int
        Where each entry of a spring's 6×6 block (rows i_x..j_z, same columns)
        lands in the CSR data array; -1 for entries on restrained dofs.
    diagonal_slots : (nf,) int
        Where each free unknown's diagonal lands in the CSR data array.
    tuple_slots : tuple of (m_t, (3 a_t)²) int
        For each set of particle tuples (m_t, a_t) the pattern was built with besides the
        springs (elements over other particle tuples), where each entry of an element's
        block lands; -1 on restrained dofs.
    """

    n_particles: int
    n_springs: int
    free: np.ndarray
    dof_index: np.ndarray
    free_dofs: np.ndarray
    indptr: np.ndarray
    indices: np.ndarray
    spring_slots: np.ndarray
    diagonal_slots: np.ndarray
    key: tuple = field(default=())
    tuple_slots: tuple = field(default=())

    @property
    def n_free(self) -> int:
        """Number of free unknowns."""
        return len(self.free_dofs)

    @property
    def nnz(self) -> int:
        """Stored entries of the stiffness pattern."""
        return len(self.indices)

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """A CSR matrix over the free unknowns with this pattern and ``data``."""
        nf = self.n_free
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(nf, nf))

    def scatter(self, blocks: np.ndarray, diagonal: np.ndarray | None = None) -> np.ndarray:
        """Sum spring blocks (m, 6, 6) and a free-dof diagonal (nf,) into CSR data."""
        slots = self.spring_slots.ravel()
        values = blocks.reshape(-1)
        keep = slots >= 0
        data = np.bincount(slots[keep], weights=values[keep], minlength=self.nnz).astype(float)
        if diagonal is not None:
            data[self.diagonal_slots] += diagonal
        return data

    def scatter_tuples(self, t: int, blocks: np.ndarray) -> np.ndarray:
        """CSR data of the blocks (m_t, 3a, 3a) of the ``t``-th set of particle tuples."""
        slots = self.tuple_slots[t].ravel()
        keep = slots >= 0
        values = np.asarray(blocks, float).reshape(-1)[keep]
        return np.bincount(slots[keep], weights=values, minlength=self.nnz).astype(float)

    def matches(self, springs_ends: np.ndarray, fixed: np.ndarray, tuples: tuple = ()) -> bool:
        """True when this structure still describes the given topology and supports
        (and the same further particle ``tuples``, a sequence of (m_t, a_t) arrays)."""
        return (
            self.n_particles == len(fixed)
            and self.n_springs == len(springs_ends)
            and np.array_equal(self.free, ~np.asarray(fixed, bool))
            and np.array_equal(self._ends, springs_ends)
            and len(self.key) - 1 == len(tuples)
            and all(np.array_equal(a, b) for a, b in zip(self.key[1:], tuples, strict=True))
        )

    @property
    def _ends(self) -> np.ndarray:
        return self.key[0]


class BlockScatter:
    """Sum spring blocks [[B, −B], [−B, B]] given as (m, 3, 3) B into a structure's CSR data.

    The same sum as :meth:`Structure.scatter` of the expanded (m, 6, 6) blocks, done in
    pieces: each off-diagonal 3×3 block belongs to exactly one spring (a model has no
    duplicate springs), so it is assigned (−B in both, B being symmetric); the
    particles' own blocks are summed per particle, 6 distinct entries each, by one
    product with the particle–spring incidence. That touches each distinct entry once
    instead of expanding every spring to 6×6 and scattering all 36 entries
    (``benchmarks/bench_linalg.py`` times both). Where :mod:`funicular.kernels` runs the
    compiled kernels (see :data:`SCATTER_COMPILED_FROM`), one compiled pass does the
    same, summing each particle's block in the same order, so both paths give the same
    data to the last bit.

    >>> import numpy as np
    >>> fixed = np.array([[1, 1, 1], [0, 0, 0], [0, 0, 0]], bool)
    >>> s = build_structure(np.array([[0, 1], [1, 2]]), fixed)
    >>> B = np.broadcast_to(np.eye(3), (2, 3, 3))
    >>> expanded = np.block([[B, -B], [-B, B]])
    >>> bool(np.allclose(BlockScatter(s).data(B), s.scatter(expanded)))
    True
    """

    _UNIQUE = (0, 1, 2, 4, 5, 8)  # entries 00 01 02 11 12 22 of a symmetric 3×3 block
    _SPREAD = (0, 1, 2, 1, 3, 4, 2, 4, 5)  # back to the 9 entries

    def __init__(self, structure: Structure) -> None:
        self.structure = structure
        self.n = structure.n_particles
        self.ends = np.asarray(structure._ends, np.int64).reshape(-1, 2)
        m = len(self.ends)
        slots = structure.spring_slots.reshape(m, 6, 6)
        self.off = []
        for block in (slots[:, :3, 3:], slots[:, 3:, :3]):
            flat = block.reshape(-1)
            source = np.flatnonzero(flat >= 0)
            self.off.append((flat[source], None if len(source) == flat.size else source))
        # each particle's own 3×3 block: its slots, found from any spring at it
        particle = np.full((self.n, 9), -1, np.int64)
        particle[self.ends[:, 1]] = slots[:, 3:, 3:].reshape(m, 9)
        particle[self.ends[:, 0]] = slots[:, :3, :3].reshape(m, 9)
        self.own = np.flatnonzero((particle >= 0).ravel())
        self.own_slots = particle.ravel()[self.own]
        # particle × spring incidence (1 at both ends): sums over the springs at each particle
        self.incidence = sp.csr_matrix(
            (np.ones(2 * m), (self.ends.T.ravel(), np.tile(np.arange(m), 2))), shape=(self.n, m)
        )

    @functools.cached_property
    def _compiled_slots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The compiled path's slots, made on its first use (a net that never takes it
        never holds them): each spring's two off-diagonal blocks (m, 3, 3) and each
        particle's own block (n, 9), compact, since that path reads them at every
        assembly."""
        structure = self.structure
        index = np.int32 if structure.nnz < 2**31 else np.int64
        slots = structure.spring_slots.reshape(len(self.ends), 6, 6)
        particle = np.full((self.n, 9), -1, index)
        particle[self.ends[:, 1]] = slots[:, 3:, 3:].reshape(-1, 9)
        particle[self.ends[:, 0]] = slots[:, :3, :3].reshape(-1, 9)
        off = [np.ascontiguousarray(b, dtype=index) for b in (slots[:, :3, 3:], slots[:, 3:, :3])]
        return off[0], off[1], particle

    def data(self, blocks3: np.ndarray, diagonal: np.ndarray | None = None) -> np.ndarray:
        """CSR data of the symmetric blocks (m, 3, 3), plus ``diagonal`` (nf,) if given."""
        structure = self.structure
        m = len(blocks3)
        compiled = kernels.compiled_if_worth(m, SCATTER_COMPILED_FROM) if m else None
        out = np.empty(structure.nnz) if compiled is not None else np.zeros(structure.nnz)
        if compiled is not None:
            off_ij, off_ji, own = self._compiled_slots
            incidence = self.incidence
            compiled.block_scatter(
                np.ascontiguousarray(blocks3, dtype=float).reshape(m, 9),
                off_ij,
                off_ji,
                incidence.indptr,
                incidence.indices,
                own,
                out,
            )
        elif m:
            flat = blocks3.reshape(m, 9)
            negative = -flat.reshape(-1)
            for slots, source in self.off:
                out[slots] = negative if source is None else negative[source]
            unique = self.incidence @ flat[:, self._UNIQUE]
            out[self.own_slots] += unique[:, self._SPREAD].reshape(-1)[self.own]
        if diagonal is not None:
            out[structure.diagonal_slots] += diagonal
        return out


def element_tuples(model) -> tuple[np.ndarray, ...]:
    """The particle tuples (m_t, a_t) of ``model``'s element sets beyond its spring table:
    what its stiffness pattern holds besides the springs."""
    from .elements import element_sets, general_sets

    return tuple(
        np.asarray(s.particles, np.int64).reshape(len(s), s.arity)
        for s in general_sets(element_sets(model))
    )


def structure_of(model, structure: Structure | None = None) -> Structure:
    """``structure`` where it still describes ``model`` (its springs, supports and every
    element set's particle tuples), else the model's own :func:`build_structure`."""
    tuples = element_tuples(model)
    if structure is not None and structure.matches(model.springs_ends, model.fixed, tuples):
        return structure
    return build_structure(model.springs_ends, model.fixed, tuples)


def build_structure(springs_ends: np.ndarray, fixed: np.ndarray, tuples: tuple = ()) -> Structure:
    """Build the :class:`Structure` of a topology.

    Parameters
    ----------
    springs_ends : (m, 2) int
    fixed : (n, 3) bool
    tuples : sequence of (m_t, a_t) int
        Further elements' particle tuples: every pair of particles in one tuple is
        coupled in the pattern, and each set gets its block slots
        (:attr:`Structure.tuple_slots`).

    Examples
    --------
    >>> import numpy as np
    >>> fixed = np.array([[1, 1, 1], [0, 0, 0], [1, 1, 1]], bool)
    >>> s = build_structure(np.array([[0, 1], [1, 2]]), fixed)
    >>> s.n_free, s.nnz
    (3, 9)
    """
    ends = np.asarray(springs_ends, np.int64).reshape(-1, 2)
    fixed = np.asarray(fixed, bool)
    n = len(fixed)
    m = len(ends)
    free = ~fixed
    flat_free = free.ravel()
    dof_index = np.full(3 * n, -1, np.int64)
    free_dofs = np.flatnonzero(flat_free)
    dof_index[free_dofs] = np.arange(len(free_dofs))
    nf = len(free_dofs)

    # The pattern is built per particle pair (3×3 blocks), then expanded to dofs: every
    # free row of particle I holds the free columns of I's neighbours J (I included) in
    # increasing order, so the three rows of one particle share one column list.
    n_free_of = free.sum(axis=1)  # free axes per particle
    rank = np.cumsum(free, axis=1) - 1  # rank of each free axis among its particle's
    base = max(n, 1)  # key of the particle pair (I, J): I * base + J
    tuples = tuple(np.asarray(t, np.int64).reshape(len(t), -1) for t in tuples)
    pairs_i = np.concatenate([ends[:, 0], ends[:, 1], np.arange(n)])
    pairs_j = np.concatenate([ends[:, 1], ends[:, 0], np.arange(n)])
    for t in tuples:  # every ordered pair of particles within each tuple
        pairs_i = np.concatenate([pairs_i, np.repeat(t, t.shape[1], axis=1).ravel()])
        pairs_j = np.concatenate([pairs_j, np.tile(t, (1, t.shape[1])).ravel()])
    block_keys = np.unique(pairs_i * base + pairs_j)  # sorted by (I, J)
    block_i, block_j = block_keys // base, block_keys % base
    width = n_free_of[block_j]  # columns each block contributes to a row of I
    row_width = np.bincount(block_i, weights=width, minlength=n).astype(np.int64)
    offset = np.cumsum(width) - width  # start of each block in the column list of I
    segment = np.zeros(n + 1, np.int64)
    segment[1:] = np.cumsum(row_width)
    offset -= segment[block_i]  # ... relative to the start of I's list
    # the column list of every particle, concatenated: free dofs of each J in block order
    column_dofs = (3 * block_j[:, None] + np.arange(3)[None, :]).ravel()
    column_dofs = column_dofs[free[block_j].ravel()]
    columns = dof_index[column_dofs]
    # rows: free dof r of particle I has row_width[I] entries, the list of I
    row_particle = free_dofs // 3
    row_length = row_width[row_particle]
    indptr = np.zeros(nf + 1, np.int64)
    indptr[1:] = np.cumsum(row_length)
    nnz = int(indptr[-1])
    entry_row = np.repeat(np.arange(nf), row_length)
    within = np.arange(nnz) - indptr[entry_row]
    u_cols = columns[segment[row_particle][entry_row] + within]

    def block_of(row_particles, col_particles):
        return np.searchsorted(block_keys, row_particles * base + col_particles)

    def slots_of(tuples_: np.ndarray) -> np.ndarray:
        # each element's block, rows and columns p0_x, p0_y, p0_z, p1_x, ..., as
        # (element, row particle, row axis, column particle, column axis): the slot is
        # the row's start, plus the particle block's offset in it, plus the column
        # axis's rank in its particle
        count, arity = tuples_.shape
        row = dof_index[3 * tuples_[:, :, None] + np.arange(3)]  # (m, a, 3)
        blocks = block_of(tuples_[:, :, None], tuples_[:, None, :])  # (m, a, a)
        slots = (
            indptr[np.maximum(row, 0)][:, :, :, None, None]
            + offset[blocks][:, :, None, :, None]
            + rank[tuples_][:, None, None, :, :]
        )
        valid = (row >= 0)[:, :, :, None, None] & free[tuples_][:, None, None, :, :]
        return np.where(valid, slots, -1).reshape(count, 9 * arity * arity)

    slots = slots_of(ends)
    tuple_slots = tuple(slots_of(t).astype(np.int64) for t in tuples)
    axis = free_dofs % 3
    diagonal_slots = (
        indptr[:-1] + offset[block_of(row_particle, row_particle)] + rank[row_particle, axis]
    )
    # SciPy keeps 32-bit indices when they fit: store them so, read-only, so that every
    # matrix of this pattern shares them (no copy per matrix, and the factorisation sees
    # the very same pattern arrays again)
    index_dtype = np.int32 if max(nnz, nf) < np.iinfo(np.int32).max else np.int64
    indptr = indptr.astype(index_dtype)
    indices = u_cols.astype(index_dtype)
    indptr.setflags(write=False)
    indices.setflags(write=False)
    return Structure(
        n_particles=n,
        n_springs=m,
        free=free,
        dof_index=dof_index,
        free_dofs=free_dofs,
        indptr=indptr,
        indices=indices,
        spring_slots=slots.astype(np.int64),
        diagonal_slots=diagonal_slots.astype(np.int64),
        key=(ends.copy(), *(t.copy() for t in tuples)),
        tuple_slots=tuple_slots,
    )
