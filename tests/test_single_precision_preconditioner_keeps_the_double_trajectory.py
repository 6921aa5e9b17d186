"""A single-precision factorisation preconditions the implicit step; the answer stays double.

From :data:`~funicular.solvers.dynamics.step_system.SINGLE_FROM` free unknowns the step's
factorisation is made in single precision where the back end can (PARDISO): its solves
are exact to about 1e-6 only, but the conjugate gradients run in double to their own,
looser tolerance, and the forces and the potential are double. Both paths are tested: the
factorisation alone, a fall against the double-precision one, and the settled form
against the static solver's answer.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import funicular.solvers.dynamics.step_system as step_system
from funicular import solve
from funicular.examples import grid
from funicular.linalg import Factorizer, available_backends
from funicular.solvers.dynamics import ImplicitEulerIntegrator, StopRules, simulate

needs_pardiso = pytest.mark.skipif(
    "pardiso" not in available_backends(), reason="single precision is PARDISO's"
)


def laplacian(n: int, shift: float) -> sp.csr_matrix:
    """A shifted 2-D Laplacian: symmetric positive definite, of n² unknowns."""
    one = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1])
    eye = sp.identity(n)
    return (sp.kron(one, eye) + sp.kron(eye, one) + shift * sp.identity(n * n)).tocsr()


@needs_pardiso
def test_a_single_precision_factorisation_solves_to_about_1e_6_in_double():
    A = laplacian(60, 0.1)
    b = np.random.default_rng(3).normal(size=A.shape[0])
    double, single = Factorizer("pardiso"), Factorizer("pardiso", single=True)
    assert single.single and not double.single
    for _ in range(2):  # the second reuses the single-precision analysis
        x64, x32 = double.factor(A).solve(b), single.factor(A).solve(b)
        assert x32.dtype == np.float64 and x32.shape == b.shape
        error = np.linalg.norm(A @ x32 - b) / np.linalg.norm(b)
        assert 1e-12 < error < 1e-5  # single precision, not double's round-off
        assert np.linalg.norm(x32 - x64) <= 1e-4 * np.linalg.norm(x64)
    assert not single.factor(-A).positive_definite  # indefiniteness is still seen


@pytest.mark.parametrize("backend", [b for b in available_backends() if b != "pardiso"])
def test_the_other_back_ends_always_factorise_in_double(backend):
    A = laplacian(30, 0.1)
    b = np.ones(A.shape[0])
    factorizer = Factorizer(backend, single=True)
    assert not factorizer.single
    x = factorizer.factor(A).solve(b)
    assert np.linalg.norm(A @ x - b) <= 1e-12 * np.linalg.norm(b)


def test_single_precision_from_the_threshold_on():
    below = ImplicitEulerIntegrator(grid(30, inset=1))
    above = ImplicitEulerIntegrator(grid(90, inset=1))
    assert below.structure.n_free < step_system.SINGLE_FROM <= above.structure.n_free
    assert not below.solver.single
    assert above.solver.single == (above.solver.backend == "pardiso")


def _fall(model, single: bool, monkeypatch, steps: int):
    monkeypatch.setattr(step_system, "SINGLE_FROM", 0 if single else 10**12)
    return simulate(model, drag=2.0, backend="pardiso", stop=StopRules(max_steps=steps))


@needs_pardiso
def test_a_fall_with_the_single_precision_factor_follows_the_double_one(monkeypatch):
    model = grid(26, stiffness=1e3)
    double = _fall(model, False, monkeypatch, 45)
    single = _fall(model, True, monkeypatch, 45)
    x64, x32 = double.state.positions, single.state.positions
    moved = float(np.abs(x64 - model.positions).max())
    # the steps' solves stop at a 5e-2 residual either way: the two paths differ by a
    # small part of the motion (about 2e-7 of it here), nowhere near the motion itself
    assert 0 < float(np.abs(x32 - x64).max()) <= 1e-5 * moved


@needs_pardiso
def test_the_settled_form_with_the_single_precision_factor_is_the_static_answer(monkeypatch):
    model = grid(12, stiffness=1e3)
    monkeypatch.setattr(step_system, "SINGLE_FROM", 0)
    run = simulate(
        model,
        drag=5.0,
        backend="pardiso",
        stop=StopRules(max_speed=1e-9, relative_residual=1e-10, max_steps=20_000),
    )
    assert run.settled, run.reason
    static = solve(model)
    span = float(np.ptp(static.positions, axis=0).max())
    assert np.abs(run.state.positions - static.positions).max() <= 1e-8 * span
