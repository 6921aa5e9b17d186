"""Far from its answer a large net's Newton step factorises in single precision; the
equilibrium is the double one.

From ``ROUGH_FROM`` free degrees of freedom the damped iterations above a relative
residual of ``ROUGH_ABOVE`` factorise in single precision (PARDISO): their steps only
need to lower the energy. The last iterations and the stability check are double. Here
the threshold is lowered so that the recorded reference nets take that path: each ends
in the equilibrium its flat start found in double (energy no higher, the same form).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import funicular.solvers._newton as newton
from funicular import solve
from funicular.linalg import Factorizer, available_backends
from static_reference import CASES, REFERENCE

pytestmark = pytest.mark.skipif(
    "pardiso" not in available_backends(), reason="single precision is PARDISO's"
)


def precisions(monkeypatch) -> list[bool]:
    """Record, per factorisation from now on, whether it was asked for in single precision."""
    calls: list[bool] = []
    factor = Factorizer.factor

    def counting(self, A, single=None):
        calls.append(bool(single))
        return factor(self, A, single)

    monkeypatch.setattr(Factorizer, "factor", counting)
    return calls


@pytest.fixture
def everywhere(monkeypatch):
    monkeypatch.setattr(newton, "ROUGH_FROM", 0)
    return precisions(monkeypatch)


@pytest.mark.parametrize("name", list(CASES))
def test_the_reference_nets_end_in_their_double_equilibrium(name, everywhere):
    reference = np.load(REFERENCE)
    energy = float(reference[f"pardiso/{name}/energy"])
    positions = reference[f"pardiso/{name}/positions"]
    result = solve(CASES[name](), backend="pardiso", factor_threads=1)
    assert result.converged and result.stable
    assert result.energy <= energy + 1e-9 * abs(energy)
    span = float(np.ptp(positions, axis=0).max())
    assert np.abs(result.positions - positions).max() <= 1e-9 * span
    assert any(everywhere) and not everywhere[-1]  # single first, the check in double


def test_below_the_threshold_every_factorisation_is_double(monkeypatch):
    calls = precisions(monkeypatch)
    solve(CASES["grid26-k1e4"](), backend="pardiso")
    assert calls and not any(calls)


def test_one_factoriser_keeps_both_precisions_analyses():
    one = sp.diags([-np.ones(49), 2 * np.ones(50), -np.ones(49)], [-1, 0, 1])
    eye = sp.identity(50)
    A = (sp.kron(one, eye) + sp.kron(eye, one) + 0.1 * sp.identity(2500)).tocsr()
    b = np.random.default_rng(5).normal(size=A.shape[0])
    factorizer = Factorizer("pardiso")
    for single, floor in ((True, 1e-5), (False, 1e-13), (True, 1e-5), (False, 1e-13)):
        x = factorizer.factor(A, single=single).solve(b)
        error = np.linalg.norm(A @ x - b) / np.linalg.norm(b)
        assert error <= floor and (error > 1e-12) == single
    assert factorizer.factorizations == 4
