"""Everything derived from topology and supports alone.

A :class:`Structure` maps particles' degrees of freedom (3 per particle) to
the free unknowns of the linear systems, holds the sparsity pattern (CSR) of
the stiffness matrix over the free unknowns, and the scatter that adds each
spring's 6×6 block and each particle's diagonal into that pattern. It is built
once per topology and reused while only values (positions, stiffness, rest
lengths, loads) change.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["Structure", "build_structure"]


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

    def matches(self, springs_ends: np.ndarray, fixed: np.ndarray) -> bool:
        """True when this structure still describes the given topology and supports."""
        return (
            self.n_particles == len(fixed)
            and self.n_springs == len(springs_ends)
            and np.array_equal(self.free, ~np.asarray(fixed, bool))
            and np.array_equal(self._ends, springs_ends)
        )

    @property
    def _ends(self) -> np.ndarray:
        return self.key[0]


def build_structure(springs_ends: np.ndarray, fixed: np.ndarray) -> Structure:
    """Build the :class:`Structure` of a topology.

    Parameters
    ----------
    springs_ends : (m, 2) int
    fixed : (n, 3) bool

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

    # dofs of each spring: (m, 6) = i_x, i_y, i_z, j_x, j_y, j_z
    dofs = (3 * ends[:, :, None] + np.arange(3)[None, None, :]).reshape(m, 6)
    local = dof_index[dofs]  # (m, 6), -1 where fixed
    rows = np.repeat(local, 6, axis=1)  # (m, 36) row of entry (a, b) is local[a]
    cols = np.tile(local, (1, 6))  # column is local[b]
    valid = (rows >= 0) & (cols >= 0)
    diag = np.arange(nf, dtype=np.int64)
    all_rows = np.concatenate([rows[valid], diag])
    all_cols = np.concatenate([cols[valid], diag])
    keys = all_rows * max(nf, 1) + all_cols
    unique, inverse = np.unique(keys, return_inverse=True)
    u_rows = unique // max(nf, 1)
    u_cols = unique % max(nf, 1)
    indptr = np.zeros(nf + 1, np.int64)
    np.add.at(indptr, u_rows + 1, 1)
    indptr = np.cumsum(indptr)
    slots = np.full((m, 36), -1, np.int64)
    n_valid = int(valid.sum())
    slots[valid] = inverse[:n_valid]
    diagonal_slots = inverse[n_valid:]
    return Structure(
        n_particles=n,
        n_springs=m,
        free=free,
        dof_index=dof_index,
        free_dofs=free_dofs,
        indptr=indptr,
        indices=u_cols.astype(np.int64),
        spring_slots=slots,
        diagonal_slots=diagonal_slots.astype(np.int64),
        key=(ends.copy(),),
    )
