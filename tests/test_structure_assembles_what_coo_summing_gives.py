"""The sparsity structure assembles exactly what summing every element block entry by entry gives.

The oracle is the plain textbook assembly: each spring's 6×6 block added entry by entry
into a dense matrix over all 3n dofs (SciPy's COO sums the duplicates), then the
restrained rows and columns struck out. Random topologies with supports restrained axis
by axis, isolated particles and fully fixed springs included. The block scatter's
compiled path (:mod:`funicular.kernels`) gives its NumPy path's data to the last bit, so
a solve takes the same iterations with either.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st

from funicular import kernels
from funicular.examples import grid
from funicular.structure import SCATTER_COMPILED_FROM, BlockScatter, build_structure


@st.composite
def topologies(draw):
    n = draw(st.integers(1, 14))
    pairs = draw(
        st.lists(
            st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)).filter(lambda p: p[0] != p[1]),
            max_size=30,
            unique_by=lambda p: (min(p), max(p)),
        )
    )
    ends = np.array(pairs, np.int64).reshape(-1, 2)
    fixed = np.array(draw(st.lists(st.booleans(), min_size=3 * n, max_size=3 * n))).reshape(n, 3)
    seed = draw(st.integers(0, 2**31 - 1))
    return ends, fixed, np.random.default_rng(seed)


def textbook(ends, fixed, blocks, diagonal):
    n = len(fixed)
    dofs = (3 * ends[:, :, None] + np.arange(3)).reshape(-1, 6)
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    full = sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(3 * n, 3 * n)).toarray()
    free = np.flatnonzero(~fixed.ravel())
    return full[np.ix_(free, free)] + np.diag(diagonal)


@pytest.fixture(autouse=True)
def restore_the_kernels():
    yield
    kernels.use_kernels(None)


def both_paths(scatter, blocks3, diagonal=None):
    """The block scatter's data with the compiled kernels and with NumPy's."""
    assert kernels.use_kernels("numba") == "numba"
    compiled = scatter.data(blocks3, diagonal)
    assert kernels.use_kernels("numpy") == "numpy"
    return compiled, scatter.data(blocks3, diagonal)


@given(topologies())
@settings(max_examples=150, deadline=None)
def test_scatter_and_block_scatter_equal_the_textbook_assembly(case):
    ends, fixed, rng = case
    structure = build_structure(ends, fixed)
    m = len(ends)
    half = rng.normal(size=(m, 3, 3))
    b3 = half + half.transpose(0, 2, 1)  # symmetric 3×3 parts
    blocks = np.block([[b3, -b3], [-b3, b3]]) if m else np.zeros((0, 6, 6))
    diagonal = rng.normal(size=structure.n_free)
    expected = textbook(ends, fixed, blocks, diagonal)
    by_entries = structure.matrix(structure.scatter(blocks, diagonal)).toarray()
    compiled, by_numpy = both_paths(BlockScatter(structure), b3, diagonal)
    np.testing.assert_allclose(by_entries, expected, rtol=0, atol=1e-12)
    for data in (compiled, by_numpy):
        np.testing.assert_allclose(structure.matrix(data).toarray(), expected, rtol=0, atol=1e-12)
    assert np.array_equal(compiled, by_numpy)


@pytest.mark.parametrize("inset", [1, 4])
def test_the_compiled_block_scatter_is_the_numpy_one_to_the_last_bit(inset):
    # a net above the size from which ``auto`` compiles, partial supports included
    model = grid(60, inset=inset).with_released(100).with_fixed(100, "y")
    structure = build_structure(model.springs_ends, model.fixed)
    rng = np.random.default_rng(inset)
    half = rng.normal(size=(model.n_springs, 3, 3)) * 10.0 ** rng.integers(
        -8, 8, (model.n_springs, 1, 1)
    )
    compiled, by_numpy = both_paths(BlockScatter(structure), half + half.transpose(0, 2, 1))
    assert np.array_equal(compiled, by_numpy)
    assert np.count_nonzero(by_numpy) > 0.9 * structure.nnz


@given(topologies())
@settings(max_examples=100, deadline=None)
def test_the_pattern_is_sorted_csr_with_every_diagonal_and_read_only(case):
    ends, fixed, _ = case
    s = build_structure(ends, fixed)
    nf = s.n_free
    assert s.indptr[0] == 0 and s.indptr[-1] == s.nnz and np.all(np.diff(s.indptr) >= 1)
    for r in range(nf):
        row = s.indices[s.indptr[r] : s.indptr[r + 1]]
        assert np.all(np.diff(row) > 0) and row.min() >= 0 and row.max() < nf
    rows = np.repeat(np.arange(nf), np.diff(s.indptr))
    assert np.array_equal(rows[s.diagonal_slots], np.arange(nf))
    assert np.array_equal(s.indices[s.diagonal_slots], np.arange(nf))
    pattern = sp.csr_matrix((np.ones(s.nnz), s.indices, s.indptr), shape=(nf, nf))
    assert (pattern != pattern.T).nnz == 0  # structurally symmetric
    assert not s.indices.flags.writeable and not s.indptr.flags.writeable


def test_a_large_grid_has_the_expected_number_of_entries():
    n = 60
    model = grid(n)  # four supports, all axes
    s = build_structure(model.springs_ends, model.fixed)
    # every free particle: its own 3×3 block and one per free neighbour, both directions
    free = ~model.fixed.all(axis=1)
    ends = model.springs_ends
    both_free = free[ends].all(axis=1).sum()
    assert s.nnz == 9 * (free.sum() + 2 * both_free)
    assert s.indices.dtype == np.int32


def test_a_static_solve_of_a_mid_size_net_does_not_import_numba_for_the_scatter():
    # importing numba and its first call cost more than the compiled scatter saves
    # over a static solve's few dozen assemblies of a net below SCATTER_COMPILED_FROM
    code = (
        "import sys\n"
        "from funicular.examples import grid\n"
        "from funicular.solvers.static import solve\n"
        "from funicular.structure import SCATTER_COMPILED_FROM\n"
        "model = grid(60)\n"
        "assert 5000 < model.n_springs < SCATTER_COMPILED_FROM\n"
        "assert solve(model).converged\n"
        "print('numba' in sys.modules)\n"
    )
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {"PYTHONPATH": src, "FUNICULAR_KERNELS": "auto", "PATH": "/usr/bin:/bin"}
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert done.stdout.strip() == "False"


def test_under_auto_once_numba_is_loaded_the_scatter_compiles_from_the_kernels_size():
    # (before numba is loaded, a mid-size net keeps NumPy: the subprocess test above)
    assert kernels.use_kernels("auto") == "numba"  # which loads numba, as an integrator does
    assert kernels.compiled_if_worth(10_000, SCATTER_COMPILED_FROM) is not None
    assert kernels.compiled_if_worth(100, SCATTER_COMPILED_FROM) is None  # below its size
    assert kernels.compiled_if_worth(SCATTER_COMPILED_FROM, SCATTER_COMPILED_FROM) is not None
    kernels.use_kernels("numpy")
    assert kernels.compiled_if_worth(SCATTER_COMPILED_FROM, SCATTER_COMPILED_FROM) is None
