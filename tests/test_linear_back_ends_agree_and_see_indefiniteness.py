"""The sparse back ends solve the same stiffness systems alike and all see indefiniteness.

PARDISO and CHOLMOD's supernodal factorisation (nested-dissection ordering) on a system
big enough to use it, SuperLU beside them; a factorisation stays usable after a newer one
of the same pattern, and across a change of the thread limits (PARDISO crashes when its
thread count changes between phases, so each instance pins its own); and the thread
limits that keep NumPy's BLAS pool from fighting the one the factorisation links.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
import threadpoolctl

from funicular.assembly import (
    springs_axial_forces,
    springs_of,
    springs_stiffness_blocks,
    springs_vectors,
)
from funicular.errors import SolverError
from funicular.examples import grid
from funicular.linalg import Factorizer, available_backends, blas_limit
from funicular.linalg.cholmod import SUPERNODAL_FROM
from funicular.structure import build_structure


def grid_stiffness(n: int, shift: float, treatment: str) -> sp.csr_matrix:
    """The tangent stiffness of a rumpled n×n grid plus ``shift`` on the diagonal."""
    model = grid(n)
    rng = np.random.default_rng(7)
    x = model.positions + rng.normal(scale=0.2, size=model.positions.shape)
    springs = springs_of(model)
    d, lengths = springs_vectors(x, springs.ends)
    forces, active = springs_axial_forces(lengths, springs)
    blocks = springs_stiffness_blocks(d, lengths, forces, active, springs, treatment=treatment)
    structure = build_structure(model.springs_ends, model.fixed)
    diagonal = np.full(structure.n_free, shift)
    return structure.matrix(structure.scatter(blocks, diagonal))


@pytest.fixture(scope="module")
def big():
    A = grid_stiffness(84, 1.0, "pd")  # positive definite
    assert A.shape[0] >= SUPERNODAL_FROM  # CHOLMOD runs supernodal on it
    return A


@pytest.mark.parametrize("backend", available_backends())
def test_each_back_end_solves_a_supernodal_size_system_to_round_off(big, backend):
    b = np.random.default_rng(1).normal(size=big.shape[0])
    factorizer = Factorizer(backend)
    for _ in range(2):  # the second factorisation reuses the symbolic analysis
        fac = factorizer.factor(big)
        assert fac.positive_definite
        x = fac.solve(b)
        assert np.linalg.norm(big @ x - b) <= 1e-10 * np.linalg.norm(b)
    assert factorizer.factorizations == 2


def test_back_ends_agree_on_the_solution(big):
    b = np.random.default_rng(2).normal(size=big.shape[0])
    solutions = [Factorizer(name).factor(big).solve(b) for name in available_backends()]
    for other in solutions[1:]:
        assert np.allclose(other, solutions[0], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("backend", available_backends())
def test_an_indefinite_system_is_reported_not_factorised(big, backend):
    exact = grid_stiffness(84, 1.0, "exact")  # its compressed springs make it indefinite
    fac = Factorizer(backend).factor(exact)
    assert not fac.positive_definite
    with pytest.raises(Exception, match="not positive definite"):
        fac.solve(np.ones(big.shape[0]))


def test_pardiso_is_the_default_back_end_when_installed():
    if "pardiso" not in available_backends():
        pytest.skip("PARDISO needs the mkl wheel: pip install '.[pardiso]'")
    assert available_backends()[0] == "pardiso"
    assert Factorizer().backend == "pardiso"


@pytest.mark.parametrize("backend", available_backends())
def test_an_older_factorisation_still_solves_its_own_matrix(big, backend):
    b = np.random.default_rng(3).normal(size=big.shape[0])
    factorizer = Factorizer(backend)
    first = factorizer.factor(big)
    second = factorizer.factor(2.0 * big)  # same pattern: a new numerical factorisation
    assert not factorizer.factor(-big).positive_definite  # and a failed one after it
    for _ in range(2):
        assert np.linalg.norm(big @ first.solve(b) - b) <= 1e-10 * np.linalg.norm(b)
        assert np.linalg.norm(2.0 * big @ second.solve(b) - b) <= 1e-10 * np.linalg.norm(b)


@pytest.mark.parametrize("backend", available_backends())
def test_thread_limits_may_change_between_factorising_and_solving(big, backend):
    b = np.random.default_rng(4).normal(size=big.shape[0])
    factorizer = Factorizer(backend)
    for factor_threads, solve_threads in [(2, 1), (1, 2), (1, 1), (2, 2)]:
        with blas_limit(1, factor_threads):
            fac = factorizer.factor(big)
        with blas_limit(solve_threads):
            x = fac.solve(b)
        assert np.linalg.norm(big @ x - b) <= 1e-10 * np.linalg.norm(b)


@pytest.mark.parametrize("backend", available_backends())
def test_a_pattern_without_stored_diagonal_entries_and_several_right_hand_sides(backend):
    A = sp.csr_matrix(([1.0, 1.0, 4.0], ([0, 1, 2], [1, 0, 2])), shape=(3, 3))
    assert not Factorizer(backend).factor(A).positive_definite  # [[0, 1], [1, 0]] block
    B = sp.csr_matrix(np.array([[2.0, -1.0, 0.0], [-1.0, 2.0, 0.0], [0.0, 0.0, 5.0]]))
    rhs = np.arange(6.0).reshape(3, 2)
    fac = Factorizer(backend).factor(B)
    assert fac.positive_definite
    assert np.allclose(B @ fac.solve(rhs), rhs, atol=1e-12)


@pytest.mark.parametrize("backend", available_backends())
def test_a_matrix_with_nan_is_not_positive_definite(backend):
    A = sp.csr_matrix(np.array([[4.0, np.nan], [np.nan, 3.0]]))
    assert not Factorizer(backend).factor(A).positive_definite


def test_an_unknown_back_end_is_named_in_the_error():
    with pytest.raises(
        SolverError,
        match="unknown linear solver back end 'umfpack'; use one of pardiso, cholmod, superlu",
    ):
        Factorizer("umfpack")


def pools():  # threadpoolctl is a core dependency
    return [(p["filepath"], p["num_threads"]) for p in threadpoolctl.threadpool_info()]


def test_blas_limit_holds_python_wheels_to_one_thread_and_gives_the_factorisation_two():
    before = dict(pools())
    with blas_limit(1, 2):
        inside = dict(pools())
    assert dict(pools()) == before  # restored on leaving
    wheels = {p: t for p, t in inside.items() if "site-packages" in p or "dist-packages" in p}
    system = {p: t for p, t in inside.items() if p not in wheels}
    assert wheels and set(wheels.values()) == {1}  # NumPy's own pool at least
    assert all(t == 2 for t in system.values())  # CHOLMOD's OpenBLAS, MKL and OpenMP


def test_blas_limit_with_one_number_limits_every_pool():
    with blas_limit(1):
        assert {t for _, t in pools()} == {1}
